"""A first run without waiting for numba: small swarms step interpreted while the
kernels compile in a detached background process.

On a machine whose numba cache does not hold this version's kernels (a fresh
install, an upgrade, a new CPU), compiling them costs ~7 s of CPU. A small
swarm runs its whole first run in less, stepping the kernels as Python
(:func:`swarmphys.jit.interpret`, same bits), while a background process
(``python -m swarmphys.tools.warmup --background``: nice 19, its own session, at most
one at a time by a lock file) compiles them into numba's cache. The next run
loads them compiled; a run still stepping when they are ready switches to them
between two steps. Large swarms (more than :data:`MAX_INTERPRETED` robot × ray
pairs) compile in the foreground as before.

The cache is known warm by a marker this module writes, once every kernel is
compiled, beside numba's files: keyed by the numba, Python and swarmphys
versions, the kernels' source files (numba's own stamp: mtime and size) and the
CPU, and naming the index files numba wrote, which must still exist.
``SWARMPHYS_FIRST_RUN=compile`` turns all of this off (compile in the foreground,
no background process), and so does numba's ``NUMBA_DISABLE_JIT=1`` (nothing to compile).
``python -m swarmphys.tools.warmup`` compiles in the foreground, or waits for a
background compile to finish. See docs/notes/performance.md.
"""

from __future__ import annotations

import fcntl
import hashlib
import importlib
import importlib.util
import json
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from .. import __version__, jit

MODE_VARIABLE = "SWARMPHYS_FIRST_RUN"
"""``auto`` (default): small first runs are interpreted; ``compile``: never."""

MAX_INTERPRETED = 300
"""Largest robots × lidar rays a first run steps interpreted (square9: 108). Python
steps the kernels at ~15–30 µs per robot-ray, ~6 ms a step here, so the 7 s of
compiling would pay off only after ~1,000 steps; beyond, compiling first is faster."""

MARKER = "swarmphys-kernels.json"
LOCK = "swarmphys-kernels.lock"
LOG = "swarmphys-kernels.log"
WARM_STEPS = 30
"""Steps of each built-in run the background compile takes: every kernel is called
with the argument types of a run (signatures), so the next run compiles nothing."""


KERNEL_MODULES = jit.KERNEL_MODULES
"""Every module that declares kernels: all imported before the key is computed, so it
covers the same files in every process (tests/tools/test_warmup.py checks the list)."""

OPTIONAL = {"envs._kernels": ("gymnasium", "pettingzoo")}
"""Modules of :data:`KERNEL_MODULES` in an extra (``rl``), with the packages it needs:
left out, in every process alike, where they are not installed."""


def _installed(name: str) -> bool:
    return all(importlib.util.find_spec(p) is not None for p in OPTIONAL.get(name, ()))


def dispatchers():
    for name in KERNEL_MODULES:
        if _installed(name):
            importlib.import_module(f"swarmphys.{name}")
    return jit.kernels()


def folder() -> Path:
    """numba's cache folder of the kernels (where it chose to write, see :mod:`swarmphys.jit`)."""
    from ..sensing import raycast

    scan = raycast.cast_scan
    return Path(dispatchers().get(scan, scan)._cache._cache_path)


def _key(kernels) -> str:
    import llvmlite.binding as ll
    import numba

    files = sorted({f.__code__.co_filename for f in kernels})
    stamps = [(f, os.stat(f).st_mtime, os.stat(f).st_size) for f in files]
    text = json.dumps([numba.__version__, sys.version, __version__, stamps,
                       ll.get_process_triple(), ll.get_host_cpu_name()])
    return hashlib.sha256(text.encode()).hexdigest()


def _indexes(kernels) -> list[str]:
    paths = (c._cache._cache_file._index_path for c in kernels.values())
    return sorted(p for p in paths if os.path.exists(p))


def state() -> str:
    """``warm`` (every kernel cached for this machine), ``failed`` (the last background
    compile failed: compile in the foreground, where an error shows) or ``cold``."""
    try:
        kernels = dispatchers()
        marker = json.loads((folder() / MARKER).read_text())
        if marker.get("key") != _key(kernels):
            return "cold"
        if marker.get("failed"):
            return "failed"
        return "warm" if all(os.path.exists(p) for p in marker["indexes"]) else "cold"
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return "cold"


def _write_marker(failed: str | None = None) -> None:
    kernels = dispatchers()
    data = {"key": _key(kernels), "indexes": _indexes(kernels), "failed": failed}
    path = folder() / MARKER
    tmp = path.with_name(f".{MARKER}.{os.getpid()}")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def _lock(wait: bool) -> int | None:
    """An open, locked descriptor of the lock file; None if another process holds it."""
    path = folder()
    path.mkdir(parents=True, exist_ok=True)
    fd = os.open(path / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def first_run(robots: int, rays: int) -> bool:
    """Whether this run steps interpreted (and then it is: :func:`swarmphys.jit.interpret`).

    True when the mode is ``auto``, the swarm is small, the cache is cold and a
    background compile is running: started here unless one already is.
    """
    if os.environ.get(MODE_VARIABLE, "auto") != "auto" or robots * rays > MAX_INTERPRETED:
        return False
    if jit.disabled():   # NUMBA_DISABLE_JIT=1: the kernels are Python already
        return False
    if jit.interpreting() or state() != "cold":
        return False
    try:
        fd = _lock(wait=False)
        if fd is not None:
            try:
                _spawn(fd)
            finally:
                os.close(fd)
    except OSError:
        return False
    jit.interpret(True, ready=ready_test(folder() / MARKER, 50, lambda: state() == "warm"))
    return True


def ready_test(marker: Path, every: int, warm: Callable[[], bool]) -> Callable[[], bool]:
    """Every ``every``-th call: whether the marker changed and ``warm()`` (one stat)."""
    calls, seen = [0], [_mtime(marker)]

    def ready() -> bool:
        calls[0] += 1
        if calls[0] % every or _mtime(marker) == seen[0]:
            return False
        seen[0] = _mtime(marker)
        return warm()

    return ready


def _mtime(path: Path) -> int | None:
    try:
        return path.stat().st_mtime_ns
    except OSError:
        return None


def _spawn(fd: int) -> None:
    """Start the background compile; it inherits the locked ``fd`` and so the lock."""
    with open(folder() / LOG, "wb") as log:
        subprocess.Popen([sys.executable, "-m", "swarmphys.tools.warmup", "--background", str(fd)],
                         stdin=subprocess.DEVNULL, stdout=log, stderr=log, pass_fds=(fd,),
                         start_new_session=True, close_fds=True)


def compile_all() -> None:
    """Call every kernel with a run's argument types: a few steps of built-in runs that
    have every shape kind, behavior, substep rule (the closing rule's all-pairs and
    grid forms), contact model and groups (waypoints too), and a swarm large enough for the
    grid-based minimum gap."""
    import numpy as np

    from ..core.records.metrics import min_gap
    from ..core.simulation import Simulation
    from ..spec.catalog import builtin_path
    from ..spec.loading import load_scenario

    closing = "physics.substep_rule=closing"
    for name, overrides in (("square9", ["behaviors.keep_distance.weight=0.5"]),
                            ("corridor", [closing]),
                            ("crowd100", [closing, "behaviors.keep_distance.weight=0.5"]),
                            ("paper/square9_kinematic", []), ("paper/square9_unicycle", []),
                            ("groups", ["robots.0.waypoints=[[4.0, 3.0], [6.8, 3.0]]"])):
        sc = load_scenario(builtin_path(name), [*overrides, f"max_steps={WARM_STEPS}",
                                                f"stall.steps={WARM_STEPS // 2}"])
        Simulation(sc).run()
    stepped = Simulation(load_scenario(builtin_path("paper/square9_kinematic"),
                                       [f"max_steps={WARM_STEPS}"]))
    while stepped.step():   # step by step: the compiled step (core/paths/stepped_worlds.py)
        pass
    min_gap(np.arange(2002.0).reshape(-1, 2), 0.1)
    if _installed("envs._kernels"):
        _env_episodes()


def _env_episodes() -> None:
    """The environments' kernels: an episode of each env to its end (the last step
    takes the passes one by one), on the small-swarm step and the general one, the
    ParallelEnv's actions over ``max_speed`` (the policy's clip)."""
    import numpy as np

    from ..envs import SwarmEnv, SwarmVectorEnv, parallel_env
    from ..spec.catalog import builtin_path
    from ..spec.loading import load_scenario

    for name in ("square9", "crowd100"):
        sc = load_scenario(builtin_path(name), [f"max_steps={WARM_STEPS // 3}"])
        env = parallel_env(sc)
        env.reset()
        while env.agents:
            env.step({a: np.array([1.0, 1.0]) for a in env.agents})
        gym = SwarmEnv(sc)
        gym.reset()
        while not any(gym.step(np.full((sc.robots.count, 2), 0.5))[2:4]):
            pass
    sc = load_scenario(builtin_path("paper/square9_kinematic"),
                       [f"max_steps={WARM_STEPS // 3}"])
    venv = SwarmVectorEnv(sc, num_envs=2)   # kinematic worlds: the compiled step of B worlds
    venv.reset(seed=1)
    for _ in range(WARM_STEPS // 3 + 2):
        venv.step(np.full(venv.action_space.shape, 1.0))


def main(argv: list[str] | None = None) -> int:
    """``python -m swarmphys.tools.warmup``: compile the kernels now (or wait for the background
    compile), then exit; ``--background FD`` is the detached process :func:`first_run` starts."""
    argv = sys.argv[1:] if argv is None else argv
    if jit.disabled():
        print("NUMBA_DISABLE_JIT is set: the kernels run as Python, nothing to compile",
              file=sys.stderr)
        return 0
    if argv[:1] == ["--background"]:
        os.nice(19)
        fd = int(argv[1])
    else:
        fd = _lock(wait=True)
    try:
        if state() == "warm":
            return 0
        try:
            compile_all()
        except Exception as e:  # said in the log; the next run compiles in the foreground
            _write_marker(failed=f"{type(e).__name__}: {e}")
            raise
        _write_marker()
        return 0
    finally:
        os.close(fd)


if __name__ == "__main__":
    sys.exit(main())
