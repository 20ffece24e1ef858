"""Compiling the kernels is said once and never timed as simulation (swarmphys.jit).

The kernels stepped as Python (a first run, swarmphys.tools.warmup) give the compiled bits,
on the small-swarm step (swarmphys.core.paths.small: square9, corridor, the paper's set-up) and
on the general one.

Each scenario runs twice in this process, compiled and with ``jit.interpret(True)``,
and everything a run writes is compared exactly: the report (less its timings),
every event row, every step's positions, statuses, leader and lidar readings."""

import json
import math
import os
import time
from pathlib import Path

import numpy as np
import pytest
from ctrl_c_helpers import ctrl_c_loop
from numba import njit

from swarmphys import Simulation, jit, load_scenario
from swarmphys.cli import COMPILING, main
from swarmphys.core.physics.substeps import speed_bound
from swarmphys.core.records.metrics import _speeds
from swarmphys.output.report import build_report
from swarmphys.spec.catalog import builtin_path

ROOT = Path(__file__).resolve().parents[2]


def fresh_kernel():
    """A kernel numba has never seen (no cache): calling it compiles, ~0.1 s or more."""

    @njit
    def kernel(a):
        out = np.empty_like(a)
        for i in range(a.shape[0]):
            for j in range(a.shape[1]):
                out[i, j] = np.sqrt(abs(a[i, j])) * 0.0
        return out.sum() + np.median(a) * 0.0 + np.linalg.norm(a) * 0.0

    return kernel


class _Compiles:
    """An observer whose first scan compiles a fresh kernel, inside the step, as a first
    run on a machine does (on every path: the hook is the public one)."""

    phases = ("scan",)

    def __init__(self) -> None:
        self.kernel = fresh_kernel()

    def on_phase(self, sim, phase: str) -> None:
        self.kernel(sim.world.positions())


def compiling_during_steps(sim: Simulation) -> None:
    """Make the run's first scan compile a fresh kernel, as a first run on a machine does."""
    sim.attach(_Compiles())


@pytest.mark.slow
def test_wall_time_leaves_out_compiling():
    sc = load_scenario(ROOT / "scenarios" / "square9.yaml", ["max_steps=20"])
    Simulation(sc).run()  # the shipped kernels: loaded or compiled outside the timing
    sim = Simulation(sc)
    compiling_during_steps(sim)
    k0, t0 = jit.seconds(), time.perf_counter()
    sim.run()
    elapsed, spent = time.perf_counter() - t0, jit.seconds() - k0
    assert sim.steps == 20
    assert spent > 0.05                     # the fresh kernel was compiled in the run...
    assert sim.wall_time < elapsed - 0.9 * spent   # ...and not counted as its time
    assert sim.wall_time > 0


@pytest.mark.slow
def test_a_command_that_compiles_says_so_once(capsys, monkeypatch):
    made = []
    original = Simulation.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        compiling_during_steps(self)
        made.append(self)

    monkeypatch.setattr(Simulation, "__init__", init)
    code = main(["run", str(ROOT / "scenarios" / "square9.yaml"), "--headless", "--quiet",
                 "--set", "max_steps=5"])
    out, err = capsys.readouterr()
    assert code == 0 and len(made) == 1
    assert err.splitlines() == [COMPILING]
    monkeypatch.undo()
    assert main(["run", str(ROOT / "scenarios" / "square9.yaml"), "--headless", "--quiet",
                 "--set", "max_steps=5"]) == 0
    assert capsys.readouterr().err == ""    # kernels already there: nothing to say


def record(name: str, overrides: list[str], interpreted: bool) -> dict:
    rows: list[dict] = []
    step = "auto"
    if overrides[:1] == ["general"]:   # the general step where the small-swarm one would go
        step, overrides = "general", overrides[1:]
    with jit.kept_as_is():
        jit.interpret(interpreted)
        sim = Simulation(load_scenario(builtin_path(name), overrides), record_trajectory=True,
                         event_sink=rows.extend, step=step)
        sim.run()
        assert jit.interpreting() is interpreted
    report = build_report(sim)
    for timing in ("wall_time_s", "steps_per_second"):
        report.pop(timing)
    recorded = sim.trajectory.arrays()   # positions, status, leader, readings (headings)
    return {"report": json.dumps(report, sort_keys=True), "events": rows, **recorded,
            "steps": sim.steps}


@pytest.mark.slow
@pytest.mark.parametrize(("name", "overrides"), [
    ("square9", []),                                   # the README's run, to its end
    ("square9", ["general", "max_steps=300"]),         # ... and through the general step
    ("corridor", ["max_steps=400"]),                   # walls: segment shapes
    ("crowd100", ["max_steps=120"]),                   # every obstacle kind, 100 robots
    ("paper/square9", ["max_steps=700"]),              # the paper's set-up, seeded jitter
    ("leader_failure/physical", ["max_steps=400"]),    # a robot leader that fails
    ("square9", ["max_steps=300", "behaviors.keep_distance.weight=0.5",
                 "robots.lidar.noise=0.01", "robots.lidar.dropout=0.1"]),
    ("square9", ["max_steps=300", "physics.substep_rule=closing"]),     # all pairs
    ("crowd100", ["max_steps=120", "physics.substep_rule=closing"]),    # its grid
    ("paper/square9_kinematic", ["max_steps=400"]),    # kinematic contacts
    ("paper/square9_unicycle", ["max_steps=400"]),     # a steered drive: gears, aiming
    ("paper/square9_differential", ["max_steps=400", "physics.contacts=kinematic"]),
    ("crowd100", ["max_steps=120", "robots.lidar.frame=robot",   # rays turned by contacts,
                  "robots.lidar.angle_start=-2.0", "robots.lidar.angle_end=2.0"]),  # a field
])
def test_interpreted_kernels_give_the_compiled_bits(name, overrides):
    compiled = record(name, overrides, interpreted=False)
    python = record(name, overrides, interpreted=True)
    assert compiled["steps"] > 100
    assert python["report"] == compiled["report"]
    assert python["events"] == compiled["events"]
    assert ("headings" in python) == ("headings" in compiled)
    for key in ("positions", "status", "leader", "readings", "headings"):
        if key not in python:
            continue
        a, b = python[key], compiled[key]
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), key   # bit for bit, NaN rows included


@pytest.mark.slow
def test_hypot_is_libms_in_both_forms():
    """CPython's math.hypot differs from libm's in the last bit for ~0.6 % of pairs;
    the kernels' np.hypot is libm's compiled and interpreted."""
    rng = np.random.default_rng(7)
    v = np.concatenate([rng.uniform(-10, 10, (50_000, 2)),
                        rng.lognormal(0, 30, (20_000, 2)) * rng.choice([-1, 1], (20_000, 2)),
                        [[0.0, 0.0], [5e-324, 5e-324], [1e308, 1e308], [math.inf, math.nan],
                         [3.0, 4.0], [-0.0, 2.0]]])
    active = np.ones(len(v), dtype=bool)
    compiled, python = _speeds(v, active), _speeds.py_func(v, active)
    assert compiled.tobytes() == python.tobytes()
    cpython = np.array([math.hypot(x, y) for x, y in v[:50_000].tolist()])
    assert np.count_nonzero(cpython != compiled[:50_000]) > 50   # so the choice matters
    assert speed_bound(v, v[::-1].copy()) == speed_bound.py_func(v, v[::-1].copy())


def test_interpret_swaps_every_module_and_back():
    from swarmphys.sensing import lidar, raycast

    with jit.kept_as_is():
        jit.interpret(True)
        assert raycast.cast_scan is lidar.cast_scan is jit.kernels()[raycast.cast_scan] \
            .py_func
        assert not hasattr(raycast.circle_alpha, "py_func")   # cast_scan's callees too
        jit.interpret(False)
        assert raycast.cast_scan is lidar.cast_scan
        assert raycast.cast_scan.py_func in jit.kernels()
    assert hasattr(raycast.circle_alpha, "py_func") and not jit.interpreting()


def test_a_run_leaves_the_interpreter_when_the_kernels_are_ready():
    sc = load_scenario(builtin_path("square9"), ["max_steps=40"])
    asked = []

    def ready() -> bool:
        asked.append(1)
        return len(asked) == 10

    with jit.kept_as_is():
        jit.interpret(True, ready=ready)
        sim = Simulation(sc)
        for _ in range(9):
            sim.step()
        assert jit.interpreting()
        sim.step()                      # the 10th step asks, gets yes, runs compiled
        assert not jit.interpreting()
        sim.run()
    assert len(asked) == 10 and sim.steps == 40


def env_episode(interpreted: bool, residual: bool) -> tuple[list, int]:
    """Everything a ParallelEnv's episode on square9 returns, with random actions half
    outside [-1, 1] (clipped) and run to its end (the last step's passes one by one)."""
    from swarmphys.envs import parallel_env

    out = []
    with jit.kept_as_is():
        jit.interpret(interpreted)
        env = parallel_env("square9", max_steps=120, residual=residual)
        rng = np.random.default_rng(5)
        obs, _ = env.reset(seed=4)
        out.append([o.tobytes() for o in obs.values()])
        while env.agents:
            obs, rew, term, trunc, info = env.step(
                {a: rng.uniform(-2.0, 2.0, 2) for a in env.agents})
            out.append(([o.tobytes() for o in obs.values()], rew, term, trunc,
                        json.dumps(info, sort_keys=True, default=repr)))
        assert jit.interpreting() is interpreted
    return out, sum(env.sim.collisions.event_counts.values())


@pytest.mark.slow
@pytest.mark.parametrize("residual", [False, True])
def test_the_environments_kernels_interpreted_give_the_compiled_bits(residual):
    pytest.importorskip("pettingzoo")
    from swarmphys.envs import _core, _kernels

    declared = jit.kernels()
    for name in ("take_actions", "after_step", "reward_sum", "observe", "settle"):
        assert getattr(_kernels, name) is declared[getattr(_kernels, name).py_func]
    with jit.kept_as_is():
        jit.interpret(True)
        assert _core.take_actions is _kernels.take_actions   # rebound in every module
        assert not hasattr(_kernels.take_actions, "py_func")
    compiled, collided = env_episode(False, residual)
    python, _ = env_episode(True, residual)
    assert len(compiled) == 121 and collided > 0
    assert python == compiled


CALLER = '''
import numba
from ...jit import kernel
from .end_rules import _cache_test_callee


@kernel
def cache_test_caller(x):
    return _cache_test_callee(x)


@numba.njit(cache=True)
def plain_caller(x):
    return _cache_test_callee(x)
'''


@pytest.mark.slow
def test_a_caller_in_another_file_recompiles_when_its_callee_changes(tmp_path):
    """The stale-cache design of swarmphys.jit: every kernel's cache key holds a
    digest of all kernel files. In a copy of the package, a kernel of ``_caller.py``
    calls a kernel of ``end_rules.py``; after the callee is edited, a new process gets
    the new result from the caller (it recompiled), while a plain ``numba.njit(cache=True)``
    caller beside it still returns the old one from numba's cache: the hazard is real."""
    import shutil
    import subprocess
    import sys

    import swarmphys

    src = Path(swarmphys.__file__).parent
    pkg = tmp_path / "pkg" / "swarmphys"
    shutil.copytree(src, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    rules = pkg / "core" / "swarm" / "end_rules.py"
    rules.write_text(rules.read_text() + "\n\n@kernel\ndef _cache_test_callee(x):\n"
                     "    return x + 1.0\n")
    (pkg / "core" / "swarm" / "_caller.py").write_text(CALLER)
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "pkg"),
           "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_DISABLE_JIT": "0"}
    probe = ("from swarmphys import jit; from swarmphys.core.swarm import _caller;"
             "print(_caller.cache_test_caller(1.0), _caller.plain_caller(1.0), jit.compiled())")

    def run():
        out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                             text=True, check=True, cwd=tmp_path).stdout.split()
        return float(out[0]), float(out[1]), int(out[2])

    assert run()[:2] == (2.0, 2.0)
    assert run() == (2.0, 2.0, 0)                     # both loaded from the cache
    rules.write_text(rules.read_text().replace("return x + 1.0", "return x + 2.0"))
    caller, plain, compiled = run()
    assert caller == 3.0 and compiled > 0             # the kernel caller recompiled
    assert plain == 2.0                               # numba alone: the stale machine code


@pytest.mark.slow
def test_numba_disable_jit_runs_as_python_and_gives_the_compiled_bits(tmp_path):
    """``NUMBA_DISABLE_JIT=1`` (a user debugging a kernel) failed every run in
    tools/warmup.py (``'function' object has no attribute '_cache'``)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "SWARMPHYS_FIRST_RUN": "auto",
           "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    args = ["run", "square9", "--headless", "--quiet", "--set", "max_steps=60"]
    done = subprocess.run([sys.executable, "-m", "swarmphys", *args, "--report",
                           str(tmp_path / "python.json")], env=env, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    warm = subprocess.run([sys.executable, "-m", "swarmphys.tools.warmup"], env=env,
                          capture_output=True, text=True, timeout=600)
    assert warm.returncode == 0 and "nothing to compile" in warm.stderr
    assert main([*args, "--report", str(tmp_path / "compiled.json")]) == 0
    python, compiled = (json.loads((tmp_path / f"{n}.json").read_text())
                        for n in ("python", "compiled"))
    for report in (python, compiled):
        for timing in ("wall_time_s", "steps_per_second"):
            report.pop(timing)
    assert python == compiled and python["steps"] == 60


BOUNDSCHECKED = """
import numba

_njit = numba.njit


def _out_of_line(*args, **kwargs):   # every kernel compiled once, as its own function
    return _njit(*args, **{**kwargs, "inline": "never"})


numba.njit = _out_of_line   # before swarmphys declares its kernels

import numpy as np
from swarmphys.core.physics.bodies import _gather
from swarmphys.sensing import raycast
from swarmphys.tools import warmup

warmup.compile_all()     # every kernel, with a run's argument types
# and the paths the warm-up leaves to their first run: the kinematic world stepped by
# the general step, the compiled whole run and run_batch, leader.over, (v, w) actions
from swarmphys import Simulation, load_scenario, run_batch
from swarmphys.envs import SwarmEnv

kin = load_scenario("paper/square9_kinematic", ["max_steps=20"])
Simulation(kin, step="general").run()
Simulation(load_scenario("paper/square9_kinematic", [  # contacts: the compiled replay
    "max_steps=300", "behaviors.keep_distance.weight=1",
    "behaviors.keep_distance.distance=0.05", "collisions.crash_speed=null"]),
    step="compiled").run()
run_batch("paper/square9_kinematic", [["max_steps=20"]], seeds=[1, 2])
# the compiled run's GJK: two robots driven through a rotated box and a polygon
from swarmphys.spec.loading import scenario_from_data
d = load_scenario("paper/square9_kinematic", ["max_steps=150"]).to_data()
d["robots"].update(count=2, max_speed=1.5,
                   formation={"type": "explicit", "positions": [[1.0, 3.0], [1.0, 4.3]]})
d["behaviors"] = {"move_to_goal": {"weight": 1.0, "speed": 1.5}}
d["obstacles"] = [{"type": "box", "center": [3.0, 3.0], "size": [0.4, 0.6], "angle": 0.4},
                  {"type": "polygon", "points": [[3.0, 4.0], [3.6, 4.2], [3.2, 4.7]]}]
Simulation(scenario_from_data(d), step="compiled").run()
Simulation(load_scenario("square9", ["max_steps=20", "leader.over=all"]),
           step="general").run()
env = SwarmEnv(load_scenario("paper/square9_unicycle", ["max_steps=10"]), action="drive")
env.reset(seed=1)
for _ in range(5):
    env.step(np.full(env.action_space.shape, 0.5))
# the shape tests only the tests call (cast_scan has the same arithmetic inline)
raycast.circle_shape_alpha(0.0, 0.0, 1.0, 0.0, 0.5, 0.0, 0.1)
raycast.segment_shape_alpha(0.0, 0.0, 1.0, 0.0, 0.5, -1.0, 0.5, 1.0, -1.0, 0.0, 0.05)
vx, vy = np.array([0.4, 0.6, 0.6, 0.4]), np.array([-0.1, -0.1, 0.1, 0.1])
nx, ny = raycast.poly_normals(vx, vy)
raycast.poly_shape_alpha(0.0, 0.0, 1.0, 0.0, vx, vy, nx, ny)
assert not any(d.targetoptions.get("inline") == "always" for d in warmup.dispatchers().values())
never = sorted(f.__qualname__ for f, d in warmup.dispatchers().items() if not d.signatures)
print("never called:", never)
try:    # with the checks on, a row past the end is an IndexError, not a read past it
    _gather(np.zeros((3, 4)), np.array([0, 1, 3]), np.zeros((3, 2)))
    print("unchecked")
except IndexError:
    print("checked")
"""


@pytest.mark.slow
def test_every_kernel_runs_with_numbas_bounds_checks(tmp_path):
    """Every kernel, compiled afresh with ``NUMBA_BOUNDSCHECK=1``, through the runs that
    warm the cache (every shape kind, behavior, substep rule, contact model, drive and
    groups, the environments): none indexes past its arrays (issue 23: ``World.add``
    on a running Simulation made the compiled kernels write past its arrays), and every
    kernel's own dispatcher ran.

    The checks are numba's, put into each array access as it lowers a kernel, before LLVM
    optimises: which index a kernel computes does not depend on where its code is
    compiled nor how well. So each kernel is compiled here once, out of line (the per-step
    kernels are otherwise inlined into every caller, ``kernel(inline="always")``), and
    unoptimised (``NUMBA_OPT=0``): 107 s of CPU instead of 247 s (2026-12-24), the same
    accesses checked."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_OPT": "0",
           "SWARMPHYS_FIRST_RUN": "compile", "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    done = subprocess.run([sys.executable, "-c", BOUNDSCHECKED], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=1800)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.splitlines()[-2:] == ["never called: []", "checked"]


def test_the_fast_lidar_checks_its_arrays_where_they_enter():
    from swarmphys.sensing.raycast import cast_scan

    ux, uy = np.array([[1.0, 0.0, -1.0, 0.0]]), np.array([[0.0, 1.0, 0.0, -1.0]])
    # no obstacles: circles (0, 3), segments (0, 7), polys (0, 4, K), counts, boxes
    empty = (np.zeros((0, 3)), np.zeros((0, 7)), np.zeros((0, 4, 1)), np.zeros(0, np.intp),
             np.zeros((0, 4)))
    every, radii = np.array([[0.0, 0.0], [0.5, 0.0], [0.0, 0.5]]), np.full(3, 0.1)
    idx = np.array([0, 1], dtype=np.intp)
    ok = cast_scan(idx, every[:2], every, radii, ux, uy, 0.1, 1.0, *empty)
    assert ok.shape == (2, 4) and ok[0, 0] == pytest.approx(0.3)   # robot 1, 0.5 m along +x
    for pos, rad, u in [(every, radii, ux),                # 3 rows of positions for 2 robots
                        (every[:2], radii[:2], ux),        # 2 radii for 3 robots
                        (every[:2], radii, np.ones((3, 4)))]:   # 3 rows of rays for 2
        with pytest.raises(IndexError, match="cast_scan"):
            cast_scan(idx, pos, every, rad, u, np.ones(u.shape), 0.1, 1.0, *empty)


def test_a_world_that_grew_behind_the_simulations_back_stops_the_step():
    from swarmphys import SimulationError

    sim = Simulation(load_scenario(builtin_path("square9"), ["max_steps=5"]))
    sim.world.owned_by(None)          # no longer run by the simulation
    sim.world.add((1.0, 1.0))
    with pytest.raises(SimulationError, match="the world has 10 robots, the simulation 9"):
        sim.step()


def _chained(root: BaseException, depth: int):
    """A call that fails as numba's interrupted parallel kernels do: SystemErrors, each
    caused by the one before, down to ``root``."""
    err = root
    for _ in range(depth):
        outer = SystemError("<function _numba_unpickle> returned a result with an exception set")
        outer.__cause__ = err
        err = outer

    def fn():
        raise err
    return fn


def test_a_ctrl_c_inside_a_compiled_call_is_raised_as_itself():
    from swarmphys.cli import Terminated

    for root in (KeyboardInterrupt(), Terminated()):
        with pytest.raises(KeyboardInterrupt) as got:
            jit.call(_chained(root, 5))
        assert got.value is root
    with pytest.raises(SystemError):   # a SystemError of another cause stays one
        jit.call(_chained(ValueError("x"), 2))
    assert jit.call(lambda a, b: a + b, 2, 3) == 5


CTRL_C_DURING_BATCHES = ctrl_c_loop(
    "import swarmphys\n"
    'sc = "paper/calibrated_kinematic"\n'
    'ov = [[f"behaviors.avoid_collision.weight={w1}", "behaviors.move_to_goal.weight=0.5"]\n'
    "      for w1 in (1, 2, 3, 4, 5, 6, 7, 8)]",
    "swarmphys.run_batch(sc, overrides=ov, seeds=[1])", 30, 1)


@pytest.mark.slow
def test_ctrl_c_during_compiled_batches_is_always_a_keyboard_interrupt():
    """30 SIGINTs at random moments of a ``run_batch`` (its parallel kernel): each one is
    a KeyboardInterrupt. Without :func:`jit.call`, 24 of these 30 were a SystemError."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", CTRL_C_DURING_BATCHES], capture_output=True,
                         text=True, timeout=300, check=True).stdout
    seen = eval(out.strip().splitlines()[-1])
    assert seen == {"KeyboardInterrupt": 30}, seen


def test_a_kernels_cache_is_saved_holding_the_folders_lock(monkeypatch):
    """numba's read-modify-write of a kernel's index runs under an exclusive lock, so two
    processes saving into one cache folder at once never both take one data file."""
    import subprocess
    import sys

    from numba.core.caching import FunctionCache

    from swarmphys.sensing import raycast

    cache = jit.kernels()[raycast.cast_scan.py_func]._cache
    lock = os.path.join(cache._cache_path, jit.SAVE_LOCK)
    probe = ("import fcntl, os, sys\nfd = os.open(sys.argv[1], os.O_RDWR)\n"
             "try:\n    fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\n    print('free')\n"
             "except OSError:\n    print('held')\n")

    def another_process() -> str:
        return subprocess.run([sys.executable, "-c", probe, lock], capture_output=True,
                              text=True, check=True).stdout.strip()

    seen = []
    monkeypatch.setattr(FunctionCache, "save_overload",
                        lambda self, sig, data: seen.append(another_process()))
    cache.save_overload(None, None)
    assert seen == ["held"]
    assert another_process() == "free"   # released after the save


def test_a_kernels_cache_is_saved_unlocked_where_locks_are_refused(monkeypatch):
    """A file system that refuses POSIX locks (NFS without its lock daemon: ENOLCK) or a
    system without ``fcntl`` (Windows) saves as numba does, unlocked, rather than fail."""
    import builtins
    import errno
    import fcntl

    from numba.core.caching import FunctionCache

    from swarmphys.sensing import raycast

    cache = jit.kernels()[raycast.cast_scan.py_func]._cache
    seen = []
    monkeypatch.setattr(FunctionCache, "save_overload",
                        lambda self, sig, data: seen.append(sig) or "saved")

    def refused(fd, cmd):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "lockf", refused)
    assert cache.save_overload("nfs", None) == "saved"
    real_import = builtins.__import__

    def no_fcntl(name, *args, **kwargs):
        if name == "fcntl":
            raise ImportError("No module named 'fcntl'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_fcntl)
    assert cache.save_overload("windows", None) == "saved"
    assert seen == ["nfs", "windows"]
