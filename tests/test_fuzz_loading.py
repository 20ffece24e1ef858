"""Fuzzing the scenario loader and the ``--set`` parser.

The only acceptable outcomes are a valid :class:`Scenario` or a
:class:`ScenarioError` that names its source (file or ``--set``); never another
exception, never a hang (each case has a wall-clock limit). Example counts
follow the hypothesis profile (``tests/conftest.py``); ``fuzz/`` holds an
atheris harness for longer campaigns.
"""

import signal
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmphys import load_scenario
from swarmphys.errors import ScenarioError
from swarmphys.spec.loading import OVERRIDE
from swarmphys.spec.scenario import Scenario

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "scenarios").rglob("*.yaml"))
TEXTS = [p.read_text() for p in SHIPPED]
LIMIT_S = 10
EXAMPLES = settings.default.max_examples

NASTY = ["", "~", "null", "-1", "0", "1e400", "-.inf", ".nan", "99999999999999999999999",
         "[]", "{}", "[[[[[]]]]]", "{a: 1}", "'x'", "!!binary aGVsbG8=", "2001-12-14",
         "!!python/object:os.system ls", "&a [1, *a]", "*nope", "yes", "0x1F", "0o17",
         "1_000", "[1, 2, 3]", "[1.0, 2.0]", "{type: circle}", "'\\x00'", "\t", "- - -",
         "? a", "'", '"', "{", "[", "%YAML 1.1", "---\n---", "...", "a: b: c", "\ufeff",
         "!!set {a, b}", "!!omap [a: 1]", "<<: {a: 1}", "&x 1", "1.5e-320", "-0.0"]


@contextmanager
def time_limit(seconds: int):
    def boom(signum, frame):
        raise TimeoutError(f"loader took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, boom)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def outcome(path, overrides=(), seed=None):
    """Load; the result is a Scenario or a ScenarioError that says where."""
    with time_limit(LIMIT_S):
        try:
            sc = load_scenario(path, list(overrides), seed)
        except ScenarioError as e:
            assert e.file is not None, e
            assert e.message
            assert str(e).startswith(e.file)
            if e.file == str(path):
                assert e.line is None or 1 <= e.line
            return e
    assert isinstance(sc, Scenario)
    return sc


def write(tmp_path_factory, data: bytes) -> Path:
    p = tmp_path_factory.mktemp("fuzz") / "s.yaml"
    p.write_bytes(data)
    return p


@settings(max_examples=3 * EXAMPLES)
@given(st.binary(max_size=2000))
def test_arbitrary_bytes(tmp_path_factory, data):
    outcome(write(tmp_path_factory, data))


@settings(max_examples=3 * EXAMPLES)
@given(st.text(max_size=2000))
def test_arbitrary_text(tmp_path_factory, text):
    outcome(write(tmp_path_factory, text.encode("utf-8", "surrogatepass")))


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(TEXTS))
    lines = text.splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 6))):
        op = draw(st.sampled_from(["delete", "insert", "replace", "dup", "swap", "indent",
                                   "value"]))
        if not lines:
            lines = ["\n"]
        i = draw(st.integers(0, len(lines) - 1))
        if op == "delete":
            del lines[i]
        elif op == "insert":
            lines.insert(i, draw(st.sampled_from(NASTY + [draw(st.text(max_size=40))])) + "\n")
        elif op == "replace":
            line = lines[i]
            a = draw(st.integers(0, len(line)))
            b = draw(st.integers(a, len(line)))
            lines[i] = line[:a] + draw(st.sampled_from(NASTY)) + line[b:]
        elif op == "dup":
            lines.insert(i, lines[i])
        elif op == "swap":
            j = draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "indent":
            lines[i] = " " * draw(st.integers(1, 4)) + lines[i]
        else:  # the value after a key's colon
            key, sep, _ = lines[i].partition(":")
            if sep:
                lines[i] = f"{key}: {draw(st.sampled_from(NASTY))}\n"
    return "".join(lines)


@settings(max_examples=10 * EXAMPLES)
@given(mutated())
def test_mutated_shipped_scenarios(tmp_path_factory, text):
    outcome(write(tmp_path_factory, text.encode("utf-8", "surrogatepass")))


KEYS = ["seed", "dt", "max_steps", "robots.count", "robots.radius", "robots.formation",
        "robots.formation.type", "robots.formation.spacing", "robots.lidar.rays",
        "obstacles", "obstacles.0", "obstacles.0.radius", "obstacles.5.radius", "obstacles.-1",
        "target", "target.on_arrival", "leader", "leader.id", "behaviors",
        "behaviors.move_to_goal.weight", "behaviors.nope.weight", "faults", "faults.0",
        "faults.0.kind", "communication.range", "arena.size.0", "arena.size.x", "name.x",
        "physics.substeps.deeper"]


@st.composite
def overrides(draw):
    if draw(st.booleans()):
        return draw(st.text(max_size=80))
    key = draw(st.sampled_from(KEYS + [draw(st.text(max_size=20))]))
    value = draw(st.sampled_from(NASTY + [draw(st.text(max_size=30))]))
    return f"{key}={value}"


@settings(max_examples=5 * EXAMPLES)
@given(st.lists(overrides(), min_size=1, max_size=3),
       st.none() | st.integers(-5, 2**70))
def test_set_overrides_and_seeds(sets, seed):
    out = outcome(ROOT / "scenarios" / "square9.yaml", sets, seed)
    if isinstance(out, ScenarioError) and out.file.startswith(OVERRIDE):
        assert out.line is None


def test_nasty_documents(tmp_path):
    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [{', '.join(['*' + chr(97 + i)] * 10)}]\n"
        for i in range(8))
    docs = {
        "laughs": laughs,
        "laughs_in_a_list": laughs.replace("h: &h", "obstacles: &h"),
        "deep_list": "robots: " + "[" * 5000 + "]" * 5000,
        "deep_map": "behaviors: " + "{a: " * 3000 + "1" + "}" * 3000,
        "deep_block": "".join("  " * i + f"k{i}:\n" for i in range(600)) + "  " * 600 + "1\n",
        "tag": "name: !!python/object/apply:os.system ['true']\n",
        "big_int": "seed: " + "9" * 5000 + "\n",
        "long_key": "x" * 100_000 + ": 1\n",
        "many_errors": "obstacles: [" + ", ".join(["1"] * 20_000) + "]\n",
        "many_positions": "robots: {count: 3, formation: {type: explicit, positions: ["
                          + ", ".join(["[1, 1]"] * 20_000) + "]}}\n",
        "nul": "name: a\x00b\n",
        "bom": "\ufeffname: x\n",
        "merge": "base: &b {radius: 0.1}\nrobots: {<<: *b, count: 2}\n",
    }
    for name, text in docs.items():
        p = tmp_path / f"{name}.yaml"
        p.write_text(text, encoding="utf-8")
        out = outcome(p)
        if name in ("laughs", "laughs_in_a_list", "deep_list", "deep_map", "tag", "nul"):
            assert isinstance(out, ScenarioError), name
    for text in ["robots.formation=" + "[" * 5000, "a" * 10_000 + "=1",
                 "obstacles=" + "[" + ", ".join(["{}"] * 20_000) + "]"]:
        outcome(ROOT / "scenarios" / "square9.yaml", [text])


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_scenario_loads(path):
    assert isinstance(outcome(path), Scenario)
