"""A first run on a cold cache: small swarms interpreted while a detached process
compiles (swarmphys.tools.warmup); the next run compiles nothing."""

import fcntl
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from swarmphys.cli import COMPILING
from swarmphys.cli.run import INTERPRETED
from swarmphys.tools import warmup


def run(env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "swarmphys", *args], env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_the_key_covers_every_module_that_declares_kernels():
    for extra in ("gymnasium", "pettingzoo", "matplotlib"):   # envs/ and reproduce/ need them
        pytest.importorskip(extra)
    import importlib
    import pkgutil

    import swarmphys
    from swarmphys import jit

    for info in pkgutil.walk_packages(swarmphys.__path__, "swarmphys."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)
    declaring = {f.__module__.removeprefix("swarmphys.") for f in jit.kernels()}
    assert declaring == set(warmup.KERNEL_MODULES)


def test_only_small_swarms_in_auto_mode(monkeypatch):
    monkeypatch.setenv(warmup.MODE_VARIABLE, "auto")
    assert not warmup.first_run(100, 12)       # 1,200 robot-rays: compiled first
    monkeypatch.setenv(warmup.MODE_VARIABLE, "compile")
    assert not warmup.first_run(9, 12)         # turned off


@pytest.mark.slow
def test_cold_first_run_then_background_compile_then_a_compiled_run(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"),
           warmup.MODE_VARIABLE: "auto"}
    env.pop("NUMBA_DEBUG_CACHE", None)
    where = subprocess.run(
        [sys.executable, "-c", "from swarmphys.tools import warmup; print(warmup.folder())"],
        env=env, capture_output=True, text=True)
    assert where.returncode == 0, where.stderr
    folder = Path(where.stdout.strip())
    folder.mkdir(parents=True, exist_ok=True)
    job = ["run", "square9", "--headless", "--quiet", "--set", "max_steps=60"]

    # another compile holds the lock: interpreted, and no second compile starts
    with open(folder / warmup.LOCK, "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        first = run(env, *job, "--report", str(tmp_path / "first.json"))
    assert first.returncode == 0, first.stderr
    assert first.stderr.splitlines() == [INTERPRETED]
    with open(folder / warmup.LOCK) as probe:
        fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)   # free: nobody was started
    assert not (folder / warmup.MARKER).exists()

    # no compile running: this run starts the background one, which holds the lock
    second = run(env, *job)
    assert second.stderr.splitlines() == [INTERPRETED]
    with open(folder / warmup.LOCK) as probe:
        try:
            fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)
            raise AssertionError("no background compile holds the lock")
        except BlockingIOError:
            pass
    waited = subprocess.run([sys.executable, "-m", "swarmphys.tools.warmup"], env=env,
                            capture_output=True, text=True, timeout=900)
    assert waited.returncode == 0, waited.stderr
    marker = json.loads((folder / warmup.MARKER).read_text())
    assert marker["failed"] is None and len(marker["indexes"]) >= 15

    # warm: nothing is compiled or interpreted, and the results are the same bits
    third = run(env, *job, "--report", str(tmp_path / "third.json"))
    assert third.returncode == 0 and third.stderr == ""
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("first.json", "third.json"))
    for timing in ("wall_time_s", "steps_per_second"):
        a.pop(timing), b.pop(timing)
    assert a == b

    # the environments too: an episode with clipped actions, to its end, compiles nothing
    episode = ("import numpy as np\nfrom swarmphys import jit\n"
               "from swarmphys.envs import SwarmEnv, parallel_env\n"
               "env = parallel_env('corridor', max_steps=20)\nenv.reset(seed=1)\n"
               "while env.agents:\n"
               "    env.step({a: np.array([1.0, -0.9]) for a in env.agents})\n"
               "gym = SwarmEnv('square9', max_steps=20, residual=True)\ngym.reset()\n"
               "while not any(gym.step(np.full((9, 2), 0.9))[2:4]):\n    pass\n"
               "print(jit.compiled())\n")
    if importlib.util.find_spec("pettingzoo") is not None:
        envs = subprocess.run([sys.executable, "-c", episode], env=env, capture_output=True,
                              text=True, timeout=600)
        assert envs.returncode == 0, envs.stderr
        assert envs.stdout.strip() == "0"

    # a failed background compile: the next runs compile in the foreground, saying so
    marker["failed"] = "MemoryError: example"
    (folder / warmup.MARKER).write_text(json.dumps(marker))
    book = next(p for p in marker["indexes"] if "small._book" in p)   # square9's metrics
    os.remove(book)
    fourth = run(env, *job)
    assert fourth.returncode == 0 and fourth.stderr.splitlines() == [COMPILING]
    assert os.path.exists(book)


def test_a_running_first_run_asks_only_when_a_new_marker_appears(tmp_path):
    marker, asked = tmp_path / warmup.MARKER, []
    marker.write_text("old")
    os.utime(marker, ns=(1, 1))
    ready = warmup.ready_test(marker, 5, lambda: asked.append(1) or len(asked) == 2)
    assert [ready() for _ in range(20)] == [False] * 20 and asked == []
    marker.write_text("new")
    assert [ready() for _ in range(5)] == [False] * 5 and asked == [1]    # asked: not yet
    assert [ready() for _ in range(5)] == [False] * 5                 # unchanged since
    marker.write_text("newer")
    os.utime(marker, ns=(2, 2))
    assert [ready() for _ in range(5)] == [False] * 4 + [True] and asked == [1, 1]
