"""The same world in IR-SIM (extra ``compare``): section 8 of ``swarmphys bench``.

IR-SIM 2.x (``pip install ir-sim``) is a Python robot simulator for navigation
and learning. :func:`irsim_world` writes a scenario's world in its YAML: the
arena, its border as a closed polyline, circle obstacles, and one omnidirectional
circle robot per swarmphys robot at the same starting position, with a 2D lidar
of the same rays (``rays`` rays 360°/``rays`` apart, reaching ``radius + range``
from the centre, as swarmphys's reach from the surface) and the same speed
limit. :func:`side_by_side` times both in one process: a swarmphys run of
``steps`` steps, then IR-SIM headless (no figure, no plotting) fed the velocities
swarmphys commanded at each step, so both move the same robots the same way.

Each simulator runs its steps in one block, turn about: stepping them
alternately, step by step, would have IR-SIM's multi-millisecond steps evict
swarmphys's working set from the CPU caches before each of its steps
(measured: a swarmphys step then costs 3–4× as much; docs/notes/performance.md).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
import time

import numpy as np

from ..core.simulation import Simulation
from ..spec.scenario import CircleObstacle, Scenario

CLOCK = time.thread_time


def available() -> str | None:
    """IR-SIM's version, or None when it is not installed."""
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            import irsim
    except ImportError:
        return None
    return irsim.__version__


def irsim_world(sc: Scenario, positions: np.ndarray, collision_mode: str = "stop") -> dict:
    """IR-SIM's world file (as a dict) for scenario ``sc`` with robots at ``positions``
    (N, 2) m. Only fixed circle obstacles and the arena border have IR-SIM shapes
    here (the perf9 world, square9, needs no more); any other obstacle or a map is a
    ValueError, never left out.

    collision_mode: IR-SIM's ``world.collision_mode``: ``stop`` (its default: a
    robot in collision stops) or ``contact`` (its rigid-body contacts).
    """
    rb = sc.robots
    rays = rb.lidar.rays
    lidar = {"name": "lidar2d", "range_min": 0.0, "range_max": rb.radius + rb.lidar.range,
             "number": rays, "angle_range": 2 * math.pi * (rays - 1) / rays}
    robots = [{"kinematics": {"name": "omni"}, "shape": {"name": "circle", "radius": rb.radius},
               "state": [float(x), float(y), 0.0], "goal": [*map(float, sc.target.center), 0.0],
               "vel_max": [rb.max_speed, rb.max_speed],
               "vel_min": [-rb.max_speed, -rb.max_speed], "sensors": [dict(lidar)]}
              for x, y in positions]
    if sc.arena.map is not None:
        raise ValueError("no IR-SIM shape here for a map (arena.map)")
    obstacles = []
    for ob in sc.obstacles:
        if not isinstance(ob, CircleObstacle) or not ob.fixed:
            raise ValueError(f"no IR-SIM shape here for {_kind(ob)}")
        obstacles.append({"shape": {"name": "circle", "radius": ob.radius},
                          "state": [*map(float, ob.center), 0.0]})
    w, h = sc.arena.size
    if sc.arena.walls:
        obstacles.append({"shape": {"name": "linestring",
                                    "vertices": [[0, 0], [w, 0], [w, h], [0, h], [0, 0]]},
                          "state": [0.0, 0.0, 0.0]})
    return {"world": {"width": float(w), "height": float(h), "step_time": sc.dt,
                      "sample_time": sc.dt, "collision_mode": collision_mode},
            "robot": robots, "obstacle": obstacles}


def _kind(ob) -> str:
    if not hasattr(ob, "type"):
        return "random obstacles"
    how = "moving " if getattr(ob, "motion", None) is not None else \
        "pushable " if getattr(ob, "pushable", None) is not None else ""
    return f"a {how}{ob.type} obstacle"


def irsim_env(world: dict):
    import yaml

    with contextlib.redirect_stdout(io.StringIO()):  # its notes on matplotlib's backends
        import irsim
    fd, path = tempfile.mkstemp(suffix=".yaml", prefix="perf9-")
    try:
        with os.fdopen(fd, "w") as f:
            yaml.safe_dump(world, f)
        with contextlib.redirect_stdout(io.StringIO()):
            return irsim.make(path, headless=True, log_level="ERROR")
    finally:
        os.unlink(path)


def _swarmphys_block(sc: Scenario, steps: int) -> tuple[float, list[np.ndarray], np.ndarray]:
    """CPU s of ``steps`` steps of a fresh run, each step's (N, 2) commands, and the
    final positions."""
    sim = Simulation(sc)
    n = sim.world.count
    commands = []
    c = CLOCK()
    for _ in range(steps):
        sim.step()
        commands.append(sim.last_scan)
    cpu = CLOCK() - c
    return cpu, [s.whole("command", n, 0.0) for s in commands], sim.positions


def _irsim_block(env, commands: list[np.ndarray]) -> float:
    ids = list(range(commands[0].shape[0]))
    actions = [[np.array([[vx], [vy]]) for vx, vy in cmd.tolist()] for cmd in commands]
    c = CLOCK()
    for act in actions:
        env.step(act, action_id=ids)
    return CLOCK() - c


def _kernel_block(sc: Scenario) -> float:
    """CPU s of the compiled run's kernel alone on ``sc``'s run (inputs built untimed)."""
    from ..core.paths import whole_run

    args = whole_run.Inputs(Simulation(sc)).args
    c = CLOCK()
    whole_run._run(*args, False)
    return CLOCK() - c


def side_by_side(sc: Scenario, steps: int, reps: int, modes: tuple[str, ...] = ("contact",),
                 *, whole: bool = False) -> list[dict]:
    """swarmphys and IR-SIM on the same world, ``reps`` turns of ``steps`` steps each
    (plus one untimed turn first): in each turn a fresh swarmphys run, then a fresh
    IR-SIM world per collision mode of ``modes`` fed its commands. One row per mode:
    CPU ms per step of each, their ratio, the least distance a robot travelled in
    swarmphys, and how far IR-SIM's robots ended from swarmphys's (m, the largest
    over robots).

    whole: time ``Simulation(sc).run()`` of a ``steps``-step run (``max_steps`` set to
    ``steps``; the compiled whole run for a kinematic scenario inside its model; the
    Simulation built untimed, as IR-SIM's world is), IR-SIM fed the commands of the same
    run stepped once beforehand (the same numbers, checked). With more than one mode,
    each turn also times the kernel alone on the same run (``whole_run._run`` of its
    inputs, built untimed) after the first mode's IR-SIM block, so each of the two
    swarmphys timings follows an IR-SIM block: ``kernel_ms_per_step`` and
    ``kernel_ratio``, what is left of a run without its Python set-up and filling."""
    if whole:
        sc = sc.model_copy(update={"max_steps": steps})
        _, commands, final = _swarmphys_block(sc, steps)
    start = Simulation(sc).world.positions()
    worlds = {mode: irsim_world(sc, start, mode) for mode in modes}
    t_sim, t_irsim, ends, paths = 0.0, dict.fromkeys(modes, 0.0), {}, set()
    t_kernel = 0.0
    for rep in range(reps + 1):
        if whole:
            sim = Simulation(sc)
            c = CLOCK()
            sim.run()
            cpu = CLOCK() - c
            paths.add(sim.step_path)
            if not np.array_equal(sim.positions, final, equal_nan=True):
                raise RuntimeError("the whole run and the stepwise run differ")
        else:
            cpu, commands, final = _swarmphys_block(sc, steps)
        t_sim += cpu if rep else 0.0
        for k, (mode, world) in enumerate(worlds.items()):
            env = irsim_env(world)
            t = _irsim_block(env, commands)
            t_irsim[mode] += t if rep else 0.0
            ends[mode] = np.array([r.state[:2, 0] for r in env.robot_list])
            if whole and k == 0 and len(modes) > 1 and "compiled" in paths:
                t_kernel += _kernel_block(sc) if rep else 0.0
    n = steps * reps
    kernel = {"kernel_ms_per_step": 1000 * t_kernel / n} if t_kernel else {}
    return [{"scenario": sc.name, "robots": len(start), "rays": sc.robots.lidar.rays,
             "steps": n, "collision_mode": mode,
             **({"step_path": "/".join(sorted(paths))} if whole else {}),
             "swarmphys_ms_per_step": 1000 * t_sim / n,
             "irsim_ms_per_step": 1000 * t_irsim[mode] / n, "ratio": t_irsim[mode] / t_sim,
             **({**kernel, "kernel_ratio": t_irsim[mode] / t_kernel} if kernel else {}),
             "least_travelled_m": float(np.nanmin(np.hypot(*(final - start).T))),
             "largest_end_gap_m": float(np.nanmax(np.hypot(*(ends[mode] - final).T)))}
            for mode in modes]
