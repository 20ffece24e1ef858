"""Every Python example in README.md and docs/ runs as a script, each code block on its
own in a fresh interpreter (as a reader pastes it into a file), and so does every
script under examples/. Long ones run with tiny arguments: each shortening below must
still find its text, so that an edited example is not silently skipped."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
_BLOCK = re.compile(r"^```python\n(.*?)^```", re.M | re.S)

SHORTER = {
    ("docs/guide/learning.md", 3): [("seeds=range(10), jobs=2", "seeds=range(2), jobs=2"),
                                     ('"paper/square9"', '"square9"')],
    ("docs/guide/sweep.md", 1): [('parse_values("0.1:10:0.1")', "[1.0]"),
                                  ("[0.1, 0.2, 0.3]", "[0.3]"), ("seeds=3", "seeds=1")],
    ("docs/guide/learning.md", 0): [("max_steps=2000", "max_steps=200")],
}
"""(page, block index): (text, its tiny replacement) pairs, for blocks that would run
for minutes as written. The shortened block keeps its shape (its workers, its guard)."""

NOT_RUN = {
    ("docs/guide/sweep.md", 0): "needs a SLURM cluster (dask_jobqueue)",
    ("docs/guide/reproduction.md", 0): "reads the results of a full `swarmphys reproduce` run",
}


def blocks():
    for page in PAGES:
        rel = page.relative_to(ROOT).as_posix()
        for i, code in enumerate(_BLOCK.findall(page.read_text(encoding="utf-8"))):
            yield pytest.param(rel, i, code, id=f"{rel}#{i}",
                               marks=[pytest.mark.skip(NOT_RUN[rel, i])]
                               if (rel, i) in NOT_RUN else [])


def test_the_tables_name_existing_blocks():
    found = {(rel, i): code for rel, i, code in (p.values for p in blocks())}
    for key, pairs in SHORTER.items():
        assert key in found, key
        for text, _ in pairs:
            assert text in found[key], f"{key}: {text!r} is no longer in the example"
    assert set(NOT_RUN) <= set(found)
    assert len(found) >= 8


def _script(tmp_path: Path, rel: str, i: int, code: str) -> Path:
    for text, tiny in SHORTER.get((rel, i), []):
        code = code.replace(text, tiny)
    path = tmp_path / "example.py"
    path.write_text(code, encoding="utf-8")
    return path


@pytest.mark.slow
@pytest.mark.parametrize(("rel", "i", "code"), blocks())
def test_every_python_block_runs_as_a_script(tmp_path, rel, i, code):
    if "swarmphys.envs" in code:
        pytest.importorskip("pettingzoo")
    script = _script(tmp_path, rel, i, code)
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, f"{rel} block {i} failed:\n{done.stderr[-3000:]}"
    assert "BrokenProcessPool" not in done.stderr


@pytest.mark.slow  # spawned worker processes fail as a user's would (13 s at load 7)
def test_a_worker_example_without_the_guard_fails(tmp_path):
    """The check above can fail: the same evaluate example without its
    ``if __name__ == "__main__":`` guard dies in its workers."""
    pytest.importorskip("pettingzoo")
    code = (
        "from swarmphys.envs import BehaviorPolicy, evaluate\n"
        "policy = BehaviorPolicy({'move_to_goal': {'weight': 1.0}}, max_speed=0.3)\n"
        "df = evaluate(policy, 'square9', seeds=range(2), jobs=2)\n"
    )
    script = tmp_path / "unguarded.py"
    script.write_text(code)
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode != 0


EXAMPLES = {
    "evolve_weights.py": ["--jobs", "1", "--generations", "1", "--popsize", "2",
                          "--train-seeds", "1", "--test-seeds", "2", "--max-steps", "40",
                          "--plot", "", "--json", "{tmp}/out.json"],
    "ppo_shared_policy.py": ["--timesteps", "512", "--max-steps", "50", "--test-seeds", "1"],
}
NEEDS = {"evolve_weights.py": ["cma", "pettingzoo"],
         "ppo_shared_policy.py": ["torch", "stable_baselines3"]}


def test_every_example_script_is_listed():
    assert sorted(p.name for p in (ROOT / "examples").glob("*.py")) == sorted(EXAMPLES)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_every_example_script_runs_with_tiny_arguments(tmp_path, name):
    for module in NEEDS[name]:
        if importlib.util.find_spec(module) is None:
            pytest.skip(f"{name} needs {module}")
    argv = [a.format(tmp=tmp_path) for a in EXAMPLES[name]]
    done = subprocess.run([sys.executable, str(ROOT / "examples" / name), *argv],
                          cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
