"""Benchmarks behind ``swarmphys bench``: the five speed targets of
``docs/notes/performance.md``, measured side by side in one process.

1. overhead: a swarmphys step with the reference ``segment`` lidar against
   the *bare engine* doing the same work in the same world: the same
   ``space.step`` substeps plus one ``segment_query_first`` per ray with the
   same filters (:class:`BareEngine`, a twin world fed the same commands);
2. the ``fast`` lidar: a swarmphys step against that bare engine;
3. scale: steps/s of 1,000 and 10,000 robots, peak memory;
4. the paper's sweep (w1, w2 ∈ 0.1..10, 10,000 runs of square9) with two
   processes, extrapolated from a sample of grid points;
5. step time against robot count, and the slope on a log–log scale;
6. the substep rule: ``closing`` against ``speed`` on crowd1000 and on
   crowd10000 at the default overlap bound, steps/s and mean substeps;
7. the learning environments (extra ``rl``): ``ParallelEnv.step`` on square9 and
   ``SwarmEnv.step`` on crowd1000 against ``Simulation.step`` with the same
   commands, and agent-steps per second;
8. IR-SIM (extra ``compare``): the perf9 world (square9: 9 robots, 12 rays, walls,
   one obstacle, 1 m/s) in IR-SIM and in swarmphys, timed in one process
   (:mod:`swarmphys.tools.compare`);
9. the small-swarm step (:mod:`swarmphys.core.small`): square9's phases with it and
   with the general step, fresh runs alternating in one process;
10. maps: a 1000 × 1000 px ``arena.map`` loads in under a second, and the lidar on
    it is at most 2× slower than on the same walls drawn as boxes;
11. steered drives: steps/s of crowd1000_unicycle (1,000 unicycles with a
    robot-frame lidar), and of crowd1000 with only its drive and lidar frame
    changed, at crowd1000's overlap bound;
12. the compiled path (:mod:`swarmphys.core.whole_run`): ``paper/square9_kinematic``
    run whole in one compiled call against the general kinematic step, fresh runs
    alternating in one process, with the compiled run's time split into its kernel
    and its pymunk replay; and a seed of the calibrated kinematic paper grid
    (10,000 runs) estimated from a sample of cells through ``run_batch``.
13. vector environments (extra ``rl``): ``SwarmVectorEnv.step`` agent-steps per second
    (robots × B × steps, zero actions, no policy time) at B = 1, 16, 256 worlds of
    ``paper/square9_kinematic`` and of ``paper/square9`` (rigid), in this process, and
    for rigid worlds in 2 worker processes too;
14. start-up: ``swarmphys --help`` and ``swarmphys scenarios`` in fresh processes
    against a bare interpreter (:mod:`swarmphys.tools.startup`).

Times are CPU time of the measuring thread (``time.thread_time``), so that
other load on the machine does not count against swarmphys; the sweep also
reports wall time.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import platform
import resource
import time

import numpy as np
import pymunk

from .. import __version__
from ..core.faults import apply_to_world
from ..core.observers import PhaseTimer
from ..core.simulation import Simulation
from ..core.world import build_world
from ..output import files as output
from ..sensing.lidar import robot_filter
from ..spec.behaviors import ray_directions
from ..spec.loading import load_scenario
from ..spec.scenario import Physics
from ..spec.seeding import generator
from .startup import format_startup, startup

CLOCK = time.thread_time
SWEEP_VALUES = [round(0.1 * k, 1) for k in range(1, 101)]
"""w1 and w2 of the paper's sweep: 0.1 .. 10 in steps of 0.1 (100 × 100 runs)."""

DEFAULT_OVERLAP = Physics.model_fields["max_overlap"].default
"""physics.max_overlap of every scenario but crowd10000 (which ships with 0.2)."""

TARGETS = {"overhead": 1.10, "fast_speedup": 3.0, "steps_per_s_1000": 100.0,
           "steps_per_s_10000": 10.0, "memory_mb_10000": 1024.0, "sweep_minutes": 5.0,
           "closing_1000": 2.0, "closing_10000": 3.0, "env_parallel": 1.3, "env_gym_1000": 1.1,
           "irsim": 50.0, "map_load_s": 1.0, "map_lidar": 2.0,
           "steps_per_s_unicycle_1000": 100.0, "compiled_speedup": 20.0,
           "grid_seed_seconds": 60.0,
           "vector_agent_steps_256": 1_000_000.0}

UNICYCLE = ["robots.drive={type: unicycle, max_angular_speed: 3.0, heading_gain: 4.0}",
            "robots.lidar.frame=robot"]
"""crowd1000_unicycle's drive and lidar frame, for crowd1000 as it ships otherwise."""


def scenario(name: str, overrides: list[str] = ()):
    return load_scenario(name, list(overrides))


def _endless(name: str, overrides: list[str] = ()):
    """The scenario with its end rules lifted, so a benchmark runs the steps it asks for."""
    return scenario(name, [*overrides, "max_steps=1000000", "stall.steps=1000000"])


class BareEngine:
    """A twin of a simulation's world with nothing of swarmphys on top.

    Built from the same scenario (same starting positions), fed the same
    target velocities and the same removals, it stays in the same state as
    the simulation; :meth:`work` is what the engine alone would spend on one
    step: one ``segment_query_first`` per ray of every active robot, then the
    physics substeps.
    """

    def __init__(self, sim: Simulation) -> None:
        sc = sim.scenario
        self.world = build_world(sc, generator(sc.seed, "formation"))
        if not np.array_equal(self.world.positions(), sim.world.positions()):
            raise RuntimeError("bare engine does not start where the simulation does")
        self.filters = [robot_filter(i) for i in range(self.world.count)]
        self.reach = sc.robots.radius + sc.robots.lidar.range
        self.offsets = self.reach * sim.lidar.directions
        self.lidar = sim.lidar
        self.dt = sc.dt

    def prepare(self, idx: np.ndarray) -> list:
        """Untimed: the rays of robots ``idx`` as (start, ends, filter) tuples of floats
        (turned by each robot's heading for a robot-frame lidar)."""
        pos = self.world.positions()
        heads = self.world.headings() if self.lidar.robot_frame else None
        out = []
        for i in idx:
            start = (float(pos[i, 0]), float(pos[i, 1]))
            offsets = self.offsets
            if heads is not None:
                ux, uy = ray_directions(self.lidar.angles, heads[i:i + 1])
                offsets = self.reach * np.stack([ux[0], uy[0]], axis=1)
            ends = [(start[0] + float(dx), start[1] + float(dy)) for dx, dy in offsets]
            out.append((start, ends, self.filters[i]))
        return out

    def work(self, rays: list, substeps: int) -> None:
        query = self.world.space.segment_query_first
        for start, ends, filt in rays:
            for end in ends:
                query(start, end, 0.0, filt)
        step, h = self.world.space.step, self.dt / substeps
        for _ in range(substeps):
            step(h)
        self.world.invalidate()

    def follow(self, sim: Simulation, before: bool) -> None:
        """Untimed: apply the faults (``before``) or crashes and arrivals of ``sim``'s last
        step, each with its meaning in the world (:func:`swarmphys.core.faults.apply_to_world`)."""
        w, k = self.world, sim.steps
        if before:
            for f in sim.faults_applied:
                if f["step"] == k - 1:
                    apply_to_world(f["kind"], f["robot"], w, f.get("factor", 1.0))
            return
        for c in sim.crashes:
            if c["step"] == k:
                w.stop_actuating(c["robot"])
        for i in np.flatnonzero(sim.arrival_step == k):
            if not sim.world.in_world[i]:
                w.remove(int(i))
            elif sim.world.joints[i] is None:
                w.stop_actuating(int(i))


def _warm_up(sc, lidar: str) -> None:
    """Step a throwaway copy of the run, so that loading the compiled kernels (numba's
    cache, a few ms once per process) is not timed as if it were a step."""
    sim = Simulation(sc, lidar=lidar)
    for _ in range(3):
        sim.step()


WHOLE_SWARM_STEPS = {"square9": 140}
"""Steps a scenario runs with its whole swarm (square9: the first crash is at step 440,
the first arrival at 920): the side-by-side timing repeats fresh runs of that length,
so that every timed step has the whole swarm scanning."""


def side_by_side(name: str, steps: int, lidar: str) -> dict:
    """Time ``steps`` swarmphys steps and the bare engine's same steps, interleaved
    (in fresh runs of at most :data:`WHOLE_SWARM_STEPS` steps)."""
    _warm_up(_endless(name), lidar)
    window = WHOLE_SWARM_STEPS.get(name, steps)
    t_sim = t_bare = wall = 0.0
    phases: dict[str, float] = {}
    n, in_sync = 0, True
    while n < steps:
        timer = PhaseTimer(CLOCK)
        sim = Simulation(_endless(name), lidar=lidar, timer=timer)
        bare = BareEngine(sim)
        done = interleave(sim, bare, min(window, steps - n))
        n += done[0]
        t_sim += done[1]
        t_bare += done[2]
        in_sync &= bool(np.array_equal(bare.world.positions(), sim.world.positions(),
                                       equal_nan=True))
        wall += timer.wall_time
        for k, v in timer.times.items():
            phases[k] = phases.get(k, 0.0) + v
        if done[0] == 0:
            break
    return {"scenario": name, "robots": sim.world.count, "lidar": lidar, "steps": n,
            "ms_per_step": 1000 * t_sim / n, "bare_ms_per_step": 1000 * t_bare / n,
            "ratio": t_sim / t_bare, "in_sync": in_sync,
            "phase_share": {k: v / wall for k, v in phases.items()},
            "final_positions": sim.world.positions()}


def interleave(sim: Simulation, bare: BareEngine, steps: int) -> tuple[int, float, float]:
    """Up to ``steps`` steps of ``sim`` and of its bare twin, alternating; (steps, CPU s
    of the simulation, CPU s of the bare engine)."""
    t_sim = t_bare = 0.0
    n = 0
    while n < steps:
        c = CLOCK()
        running = sim.step()
        t_sim += CLOCK() - c
        if sim.steps == n:
            break
        n += 1
        bare.follow(sim, before=True)
        scan = sim.last_scan
        idx = scan.robots
        bare.world.set_targets(idx, scan.command)
        rays = bare.prepare(idx)
        c = CLOCK()
        bare.work(rays, sim.substeps)
        t_bare += CLOCK() - c
        bare.follow(sim, before=False)
        if not running:
            break
    return n, t_sim, t_bare


def time_steps(name: str, steps: int, lidar: str = "fast", overrides: list[str] = ()) -> dict:
    """CPU time of ``steps`` steps (end rules lifted) and how it splits into phases."""
    _warm_up(_endless(name, overrides), lidar)
    timer = PhaseTimer(CLOCK)
    sim = Simulation(_endless(name, overrides), lidar=lidar, timer=timer)
    c = CLOCK()
    n = substeps = 0
    while n < steps and sim.step():
        n += 1
        substeps += sim.substeps
    cpu = CLOCK() - c
    return {"scenario": name, "robots": sim.world.count, "lidar": lidar, "steps": n,
            "max_overlap": sim.scenario.physics.max_overlap, "mean_substeps": substeps / n,
            "ms_per_step": 1000 * cpu / n, "steps_per_second": n / cpu,
            "phase_share": {k: v / timer.wall_time for k, v in timer.times.items()},
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def drives(quick: bool = False) -> list[dict]:
    """Section 11: 1,000 unicycles, as shipped (crowd1000_unicycle) and at crowd1000's
    own overlap bound (crowd1000 with the same drive)."""
    n = 20 if quick else 100
    rows = [time_steps("crowd1000_unicycle", n), time_steps("crowd1000", n, "fast", UNICYCLE)]
    rows[1]["scenario"] = "crowd1000 + unicycle"
    return rows


def _in_fresh_process(fn, *args):
    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(fn, args)


def _warm_worker_done(_: int) -> None:
    """A no-op task: returns once the worker's initializer has run."""


def sweep_run(params: tuple[float, float]) -> dict:
    """One run of the paper's sweep; module level so that a process pool can pickle it."""
    w1, w2 = params
    sc = scenario("square9", [f"behaviors.avoid_collision.weight={w1}",
                              f"behaviors.move_to_goal.weight={w2}"])
    c = CLOCK()
    sim = Simulation(sc).run()
    return {"w1": w1, "w2": w2, "steps": sim.steps, "end_reason": sim.end_reason,
            "arrived": int(np.sum(sim.arrival_step >= 0)), "cpu_s": CLOCK() - c}


def _warm_worker() -> None:
    """Pool initializer: load the compiled kernels once per worker, untimed (a sweep pays
    this once per process, ~0.5 s, not once per run)."""
    Simulation(scenario("square9", ["max_steps=3"])).run()


def sweep_sample(runs: int, jobs: int = 2, seed: int = 0) -> dict:
    """Time ``runs`` grid points of the sweep (a random sample unless all 10,000)."""
    grid = [(w1, w2) for w1 in SWEEP_VALUES for w2 in SWEEP_VALUES]
    if runs < len(grid):
        pick = np.random.default_rng(seed).choice(len(grid), size=runs, replace=False)
        grid = [grid[i] for i in sorted(pick)]
    t = time.perf_counter()
    with mp.get_context("spawn").Pool(jobs, initializer=_warm_worker) as pool:
        pool.map(_warm_worker_done, range(jobs), chunksize=1)
        start = time.perf_counter() - t
        t = time.perf_counter()
        rows = pool.map(sweep_run, grid, chunksize=1)
    wall = time.perf_counter() - t
    total = len(SWEEP_VALUES) ** 2
    cpu = sum(r["cpu_s"] for r in rows)
    ends = {}
    for r in rows:
        ends[r["end_reason"]] = ends.get(r["end_reason"], 0) + 1
    return {"runs": len(rows), "jobs": jobs, "extrapolated": len(rows) < total,
            "startup_s": start, "wall_s": wall, "cpu_s": cpu,
            "mean_steps": float(np.mean([r["steps"] for r in rows])),
            "mean_cpu_ms_per_run": 1000 * cpu / len(rows), "end_reasons": ends,
            "estimated_minutes_wall": (start + wall * total / len(rows)) / 60,
            "estimated_minutes_cpu": cpu / jobs * total / len(rows) / 60}


def scaling(counts: list[int], steps: int) -> dict:
    """ms per step (fast lidar) of crowd10000's world with ``count`` robots and the
    default overlap bound; log–log slope."""
    rows = [time_steps("crowd10000", steps,
                       overrides=[f"robots.count={n}", f"physics.max_overlap={DEFAULT_OVERLAP}"])
            for n in counts]
    n = np.array([r["robots"] for r in rows], float)
    t = np.array([r["ms_per_step"] for r in rows])
    big = n >= 100
    slope_all = float(np.polyfit(np.log(n), np.log(t), 1)[0])
    slope_big = float(np.polyfit(np.log(n[big]), np.log(t[big]), 1)[0]) if big.sum() >= 2 \
        else None
    return {"rows": [{"robots": r["robots"], "ms_per_step": r["ms_per_step"],
                      "phase_share": r["phase_share"]} for r in rows],
            "slope": slope_all, "slope_from_100": slope_big}


def substep_rules(quick: bool = False) -> list[dict]:
    """``closing`` against ``speed``: crowd1000, and crowd10000 at the default overlap
    bound, each rule in a fresh process; rows with both timings and their ratio."""
    rows = []
    for name, steps in (("crowd1000", 20 if quick else 100), ("crowd10000", 10 if quick else 30)):
        bound = [f"physics.max_overlap={DEFAULT_OVERLAP}"]
        runs = {rule: _in_fresh_process(time_steps, name, steps, "fast",
                                        [*bound, f"physics.substep_rule={rule}"])
                for rule in ("speed", "closing")}
        rows.append({"scenario": name, "robots": runs["speed"]["robots"], "steps": steps,
                     "speed": runs["speed"], "closing": runs["closing"],
                     "ratio": runs["closing"]["steps_per_second"]
                     / runs["speed"]["steps_per_second"]})
    return rows


MAP_PIXELS, MAP_ROOMS, MAP_WALL_PX, MAP_DOOR_PX = 1000, 10, 4, 24
"""The map benchmark's plan: 1000 × 1000 px at 1 cm, 10 × 10 rooms of 1 m, walls 4 px
thick, a 24 px door in the middle of every wall between two rooms."""


def _map_plan() -> tuple[np.ndarray, list[tuple[float, float, float, float]]]:
    """The benchmark's floor plan as pixels (row 0 the top; 0 = wall) and as the boxes
    a user would draw by hand, one per wall piece between doors (x0, y0, x1, y1) m."""
    n, room, t, door = MAP_PIXELS, MAP_PIXELS // MAP_ROOMS, MAP_WALL_PX, MAP_DOOR_PX
    img = np.full((n, n), 255, dtype=np.uint8)
    boxes = []
    res = 1.0 / room
    for k in range(1, MAP_ROOMS):
        a = k * room - t // 2
        for j in range(MAP_ROOMS):               # pieces between doors
            lo, hi = j * room, (j + 1) * room
            mid = (lo + hi) // 2
            for p0, p1 in ((lo, mid - door // 2), (mid + door // 2, hi)):
                img[a:a + t, p0:p1] = 0           # a horizontal wall (rows a..a+t)
                img[p0:p1, a:a + t] = 0           # a vertical wall (columns a..a+t)
                boxes.append((p0 * res, (n - a - t) * res, p1 * res, (n - a) * res))
                boxes.append((a * res, (n - p1) * res, (a + t) * res, (n - p0) * res))
    return img, boxes


def map_walls(quick: bool = False) -> dict:
    """Section 10: a 1000 × 1000 px map loads (decode, cut into boxes, validate, build
    the world) in under a second, and the lidar on it is at most 2× slower than on the
    same walls drawn as box obstacles; 1,000 robots, 10 per room, fast lidar."""
    import os
    import tempfile

    from PIL import Image

    from ..spec import maps
    from ..spec.loading import scenario_from_data

    img, boxes = _map_plan()
    room = 1.0
    pos = [[i * room + 0.2 + 0.15 * (k % 5), j * room + 0.35 + 0.3 * (k // 5)]
           for i in range(MAP_ROOMS) for j in range(MAP_ROOMS) for k in range(10)]
    base = {"name": "map_bench", "max_steps": 1000000, "stall": {"steps": 1000000},
            "robots": {"count": len(pos), "formation": {"type": "explicit", "positions": pos},
                       "radius": 0.05, "lidar": {"rays": 12, "range": 0.5}},
            "target": {"center": [5.5, 5.5], "radius": 0.1}}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "plan.png")
        Image.fromarray(img).save(path)
        _warm_up(scenario_from_data({**base, "arena": {"size": [10.0, 10.0]},
                                     "max_steps": 3}), "fast")
        maps._load.cache_clear()
        c = CLOCK()
        sc_map = scenario_from_data({**base, "arena": {"map": path, "resolution": 0.01}})
        t_load = CLOCK() - c
        c = CLOCK()
        sim_map = Simulation(sc_map)
        t_build = CLOCK() - c
        sc_box = scenario_from_data({**base, "arena": {"size": [10.0, 10.0]},
                                     "obstacles": [{"type": "box",
                                                    "center": [(a + c) / 2, (b + d) / 2],
                                                    "size": [c - a, d - b]}
                                                   for a, b, c, d in boxes]})
        c = CLOCK()
        sim_box = Simulation(sc_box)
        t_build_boxes = CLOCK() - c
        shapes = len(sc_map.arena.map_walls().rects)
    scans = 3 if quick else 20
    times = {}
    for label, sim in (("map", sim_map), ("boxes", sim_box)):
        idx = np.arange(sim.world.count)
        p = sim.world.positions()
        sim.lidar.scan(sim.world, idx, p)          # compile and cache the static shapes
        c = CLOCK()
        for _ in range(scans):
            readings = sim.lidar.scan(sim.world, idx, p)
        times[label] = (CLOCK() - c) / scans
        times[label + "_readings"] = readings
    a, b = times.pop("map_readings"), times.pop("boxes_readings")
    hit = np.isfinite(a) & np.isfinite(b)
    same = bool(np.array_equal(np.isfinite(a), np.isfinite(b)))
    diff = float(np.max(np.abs(a[hit] - b[hit]), initial=0.0))
    return {"pixels": MAP_PIXELS * MAP_PIXELS, "map_boxes": shapes, "drawn_boxes": len(boxes),
            "load_s": t_load, "build_s": t_build, "build_boxes_s": t_build_boxes,
            "robots": len(pos), "scans": scans,
            "map_scan_ms": 1000 * times["map"], "boxes_scan_ms": 1000 * times["boxes"],
            "ratio": times["map"] / times["boxes"], "same_hits": same,
            "largest_difference_m": diff}


def format_map(r: dict | None, t: dict) -> list[str]:
    """Section 10 of the table: maps from images."""
    if r is None:
        return []
    load = r["load_s"] + r["build_s"]
    return ["", f"10. maps: a {r['pixels']:,}-pixel PNG (1000 × 1000) becomes {r['map_boxes']:,} "
            f"boxes (the same walls by hand: {r['drawn_boxes']:,})",
            f"   load {r['load_s']:.3f} s + world {r['build_s']:.3f} s = {load:.3f} s "
            f"(target < {t['map_load_s']:.0f} s)  {_mark(load < t['map_load_s'])}; the world "
            f"with the drawn boxes builds in {r['build_boxes_s']:.3f} s",
            f"   lidar of {r['robots']:,} robots: {r['map_scan_ms']:.2f} ms on the map, "
            f"{r['boxes_scan_ms']:.2f} ms on the drawn boxes, ratio {r['ratio']:.2f} "
            f"(target ≤ {t['map_lidar']:.0f})  {_mark(r['ratio'] <= t['map_lidar'])}; "
            f"same rays hit {r['same_hits']}, readings within {r['largest_difference_m']:.1e} m"]


EXACT_ACTIONS = {"square9": ["robots.max_speed=0.5"]}
"""Overrides for the env section's follow check: an env action is a command / top
speed, and × top speed gives the command back bit for bit only for a power of two
(square9's fitted 0.445 m/s differs in the last bit, and the runs part)."""


def _env_pair(name: str, kind: str, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """CPU s of each ``Simulation.step`` and of each env step, over one fresh run each,
    stepped in turn (which goes first alternates) so that both meet the same load on a
    shared machine: entry k of both is the same step of the same state. The env is fed
    the commands the built-in controller gives, computed outside the timer: a policy's
    time is not the environment's."""
    from ..core.controller import Controller
    from ..envs import SwarmEnv, parallel_env

    sc = _endless(name, EXACT_ACTIONS.get(name, []))
    sim = Simulation(sc)
    env = parallel_env(sc) if kind == "parallel" else SwarmEnv(sc)
    env.reset(seed=sc.seed)
    ctl, speed = Controller(sc), sc.robots.max_speed
    names = [f"robot_{i}" for i in range(sc.robots.count)]
    t_sim, t_env = [], []
    n = 0
    while n < steps:
        act = ctl.command(env.sim.sensed) / speed
        alive = np.flatnonzero(env.sim.active)
        if kind == "parallel":
            act = {names[i]: act[k] for k, i in enumerate(alive)}
        else:
            full = np.zeros((len(names), 2))
            full[alive] = act
            act = full
        if n % 2:
            c = CLOCK()
            env.step(act)
            t_env.append(CLOCK() - c)
        c = CLOCK()
        going = sim.step()
        t_sim.append(CLOCK() - c)
        if not n % 2:
            c = CLOCK()
            env.step(act)
            t_env.append(CLOCK() - c)
        n += 1
        if not going:
            break
    if not np.array_equal(env.sim.positions, sim.positions, equal_nan=True):
        raise RuntimeError(f"the {kind} env did not follow the simulation on {name}")
    return np.array(t_sim), np.array(t_env)


def env_overhead(quick: bool = False) -> list[dict] | None:
    """Section 7: the environments' step against the Simulation's (None without ``rl``).

    ``ratio``, checked against the target, is the median over steps of env / sim for
    the same step: a burst of load on a shared machine slows one step of one side
    threefold, which moves a ratio of totals but not the median of the pairs.
    ``ratio_of_totals`` is beside it."""
    try:
        import gymnasium  # noqa: F401
        import pettingzoo  # noqa: F401
    except ImportError:
        return None
    rows = []
    for name, kind, steps, reps in (("square9", "parallel", WHOLE_SWARM_STEPS["square9"],
                                     1 if quick else 7),
                                    ("crowd1000", "gym", 5 if quick else 30,
                                     1 if quick else 3)):
        _env_pair(name, kind, 3)  # warm-up: kernels loaded, caches filled
        pairs = [_env_pair(name, kind, steps) for _ in range(reps)]
        t_sim = np.concatenate([p[0] for p in pairs])
        t_env = np.concatenate([p[1] for p in pairs])
        n = len(t_sim)
        robots = load_scenario(name).robots.count
        rows.append({"scenario": name, "env": kind, "robots": robots, "steps": n,
                     "sim_ms_per_step": 1000 * t_sim.sum() / n,
                     "env_ms_per_step": 1000 * t_env.sum() / n,
                     "ratio": float(np.median(t_env / t_sim)),
                     "ratio_of_totals": float(t_env.sum() / t_sim.sum()),
                     "agent_steps_per_second": robots * n / t_env.sum()})
    return rows


def irsim_comparison(quick: bool = False) -> dict | None:
    """Section 8: IR-SIM against swarmphys on the perf9 world, with IR-SIM's rigid
    contacts (the same motion) and its default collision mode, in which a robot stops
    at its first contact (None without ``compare``)."""
    from . import compare

    version = compare.available()
    if version is None:
        return None
    sc = _endless("square9")
    _warm_up(sc, "fast")
    steps, reps = WHOLE_SWARM_STEPS["square9"], (1 if quick else 10)
    return {"irsim": version,
            "rows": compare.side_by_side(sc, steps, reps, ("contact", "stop"))}


def _phase_run(sc, steps: int, small_step: bool) -> dict:
    """CPU time per step, in all and per phase group, of one fresh run of ``steps``
    steps through the small-swarm step or the general one."""
    timer = PhaseTimer(CLOCK)
    sim = Simulation(sc, timer=timer, step="small" if small_step else "general")
    c = CLOCK()
    n = 0
    while n < steps and sim.step():
        n += 1
    return {"ms_per_step": 1000 * (CLOCK() - c) / n,
            "phases_ms": {k: 1000 * v / n for k, v in timer.times.items()}}


def small_step(quick: bool = False, name: str = "square9") -> dict:
    """Section 9: the medians over fresh runs of :data:`WHOLE_SWARM_STEPS` steps,
    alternately through the small-swarm step and the general one."""
    sc, steps = _endless(name), WHOLE_SWARM_STEPS.get(name, 140)
    _warm_up(sc, "fast")
    runs = {True: [], False: []}
    for _ in range(5 if quick else 40):
        for way in (True, False):
            runs[way].append(_phase_run(sc, steps, way))
    out = {"scenario": name, "steps": steps, "runs": len(runs[True])}
    for way, key in ((True, "small"), (False, "general")):
        rows = runs[way]
        out[key] = {"ms_per_step": float(np.median([r["ms_per_step"] for r in rows])),
                    "phases_ms": {k: float(np.median([r["phases_ms"][k] for r in rows]))
                                  for k in rows[0]["phases_ms"]}}
    out["speedup"] = out["general"]["ms_per_step"] / out["small"]["ms_per_step"]
    return out


def compiled_run(quick: bool = False, name: str = "paper/square9_kinematic",
                 sample: int | None = None) -> dict:
    """Section 12: CPU µs per step of whole runs of ``name``, compiled (``step="auto"``)
    and general (``step="general"``) alternately, medians; and a calibrated kinematic
    grid seed estimated from ``sample`` random cells run by ``run_batch``."""
    from ..core import whole_run

    sc = load_scenario(name)
    Simulation(sc).run()
    Simulation(sc, step="general").run()
    runs: dict[str, list[float]] = {"compiled": [], "general": [], "kernel": [], "replay": []}
    steps = 0
    for _ in range(3 if quick else 15):
        for way in ("compiled", "general"):
            sim = Simulation(sc, step="auto" if way == "compiled" else way)
            c = CLOCK()
            sim.run()
            runs[way].append((CLOCK() - c) / sim.steps * 1e6)
            steps = sim.steps
        sim = Simulation(sc)
        inputs = whole_run.Inputs(sim)
        c = CLOCK()
        res = whole_run._Result(whole_run._run(*inputs.args, False), inputs)
        runs["kernel"].append((CLOCK() - c) / res.steps * 1e6)
        c = CLOCK()
        whole_run._replay(sim, inputs, res)
        runs["replay"].append((CLOCK() - c) / max(1, res.flagged_last) * 1e6)
        replayed = int(res.flagged_last)
    out = {"scenario": name, "steps": steps, "replayed_steps": replayed,
           **{f"{k}_us_per_step": float(np.median(v)) for k, v in runs.items()}}
    out["speedup"] = out["general_us_per_step"] / out["compiled_us_per_step"]
    out["grid"] = grid_seed(sample or (40 if quick else 400))
    return out


def grid_seed(sample: int, seed: int = 0) -> dict:
    """A seed of the calibrated kinematic paper grid (``paper/calibrated_kinematic``
    over w1, w2 ∈ 0.1..10): ``sample`` random cells at seed 1 through ``run_batch``
    (chunks of 64 over numba's threads), CPU and wall time per run, × 10,000."""
    import numba

    from ..core.whole_run import run_batch

    rng = np.random.default_rng(seed)
    cells = rng.choice(len(SWEEP_VALUES) ** 2, size=sample, replace=False)
    overrides = [[f"behaviors.avoid_collision.weight={SWEEP_VALUES[k // 100]}",
                  f"behaviors.move_to_goal.weight={SWEEP_VALUES[k % 100]}"] for k in cells]
    run_batch("paper/calibrated_kinematic", overrides[:2])   # compiled and warm
    cpu, wall = time.process_time(), time.perf_counter()
    reports = run_batch("paper/calibrated_kinematic", overrides)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    n = len(SWEEP_VALUES) ** 2
    return {"sample": sample, "threads": numba.get_num_threads(),
            "mean_steps": float(np.mean([r["steps"] for r in reports])),
            "compiled": sum(r["step_path"] == "compiled" for r in reports),
            "cpu_ms_per_run": 1000 * cpu / sample, "wall_ms_per_run": 1000 * wall / sample,
            "estimated_seconds_cpu": cpu / sample * n,
            "estimated_seconds_wall": wall / sample * n}


def format_compiled(res: dict | None, t: dict) -> list[str]:
    """Section 12 of the table: the compiled path."""
    if res is None:
        return []
    g = res["grid"]
    return ["", f"12. compiled path: {res['scenario']} ({res['steps']} steps), CPU µs per step, "
            "medians of fresh whole runs alternating",
            f"   general {res['general_us_per_step']:.1f}   compiled "
            f"{res['compiled_us_per_step']:.1f} (kernel {res['kernel_us_per_step']:.1f} a step, "
            f"pymunk replay {res['replay_us_per_step']:.1f} a step over "
            f"{res['replayed_steps']} steps)",
            f"   {res['speedup']:.1f}× faster (target ≥ {t['compiled_speedup']:.0f}×)  "
            f"{_mark(res['speedup'] >= t['compiled_speedup'])}",
            f"   calibrated kinematic grid seed, {g['sample']} cells through run_batch on "
            f"{g['threads']} threads ({g['compiled']} compiled, {g['mean_steps']:.0f} steps "
            f"a run): {g['cpu_ms_per_run']:.2f} ms CPU, {g['wall_ms_per_run']:.2f} ms wall a run",
            f"   estimate {g['estimated_seconds_wall']:.0f} s wall, "
            f"{g['estimated_seconds_cpu']:.0f} s CPU for 10,000 runs "
            f"(target ≤ {t['grid_seed_seconds']:.0f} s wall)  "
            f"{_mark(g['estimated_seconds_wall'] <= t['grid_seed_seconds'])}"]


VECTOR_SCENARIOS = ("paper/square9_kinematic", "paper/square9")
VECTOR_SIZES = (1, 16, 256)


def vector_envs(quick: bool = False) -> list[dict] | None:
    """Section 13: agent-steps per second of ``SwarmVectorEnv.step`` (None without
    ``rl``): robots × B × steps, zero actions (no policy time), at B = 1, 16, 256. The
    kinematic worlds take the compiled step (one thread, and at B = 256 two threads
    too); the rigid ones are stepped in turn in this process, and in 2 worker
    processes (over wall time: the workers' CPU is not this process's). The rest is
    over CPU time (of every thread). Episodes never end in the window (``max_steps``
    and ``stall.steps`` lifted just past it, so no autoreset is timed and the stall
    ring stays small), and the worlds are stepped a few times first (kernels loaded)."""
    try:
        from ..envs import SwarmVectorEnv
    except ImportError:
        return None
    rows = []
    budget = 2_000 if quick else 20_000  # world-steps per measurement
    runs = [(name, b, None, 1) for name in VECTOR_SCENARIOS for b in VECTOR_SIZES]
    runs.insert(len(VECTOR_SIZES), ("paper/square9_kinematic", VECTOR_SIZES[-1], None, 2))
    runs += [("paper/square9", b, 2, 1) for b in VECTOR_SIZES[1:]]
    for name, b, workers, threads in runs:
        steps = max(3, budget // b)
        sc = load_scenario(name, [f"max_steps={steps + 10}", f"stall.steps={steps + 10}"])
        venv = SwarmVectorEnv(sc, num_envs=b, workers=workers, threads=threads)
        try:
            venv.reset(seed=sc.seed)
            zero = np.zeros(venv.action_space.shape)
            for _ in range(2):
                venv.step(zero)
            c, w = CLOCK(), time.perf_counter()
            for _ in range(steps):
                venv.step(zero)
            cpu, wall = CLOCK() - c, time.perf_counter() - w
            path = "compiled" if venv._compiled is not None else \
                "in turn" if workers is None else "workers"
        finally:
            venv.close()
        agent_steps = sc.robot_count * b * steps
        rows.append({"scenario": name, "contacts": sc.physics.contacts, "num_envs": b,
                     "workers": workers or 1, "threads": threads, "path": path,
                     "robots": sc.robot_count, "steps": steps,
                     "cpu_s": cpu, "wall_s": wall,
                     "agent_steps_per_second": agent_steps / (cpu if workers is None
                                                              else wall),
                     "wall_agent_steps_per_second": agent_steps / wall,
                     "clock": "cpu" if workers is None else "wall"})
    return rows


def format_vector(rows: list[dict] | None, t: dict) -> list[str]:
    """Section 13 of the table: the vector environment's agent-steps per second."""
    if rows is None:
        return ["", "13. vector environments: not measured (pip install 'swarmphys[rl]')"]
    goal = t.get("vector_agent_steps_256", 1_000_000.0)
    out = ["", f"13. vector environments: SwarmVectorEnv agent-steps/s, zero actions (target ≥ "
           f"{goal:,.0f} for the kinematic square9 at B = 256); kinematic worlds on the "
           "compiled step (numba threads), rigid ones in turn in this process (CPU time of "
           "every thread) or in 2 worker processes (wall time); last column: all over wall "
           "time, which other load on the machine slows",
           f"   {'scenario':<26}{'contacts':<11}{'B':>5}{'path':>10}{'workers':>8}"
           f"{'threads':>8}{'steps':>7}{'agent-steps/s':>15}  clock{'wall time':>11}"]
    for r in rows:
        mark = ""
        if r["contacts"] == "kinematic" and r["num_envs"] == 256:
            mark = f"  {_mark(r['agent_steps_per_second'] >= goal)}"
        out.append(f"   {r['scenario']:<26}{r['contacts']:<11}{r['num_envs']:>5}"
                   f"{r.get('path', ''):>10}{r['workers']:>8}{r.get('threads', 1):>8}"
                   f"{r['steps']:>7}{r['agent_steps_per_second']:>15,.0f}"
                   f"  {r['clock']:<5}{r['wall_agent_steps_per_second']:>11,.0f}{mark}")
    return out


def run_benchmarks(quick: bool = False, sweep_runs: int | None = None) -> dict:
    steps = {"square9": 150, "crowd100": 30, "crowd1000": 5} if quick else \
        {"square9": 1000, "crowd100": 200, "crowd1000": 30}
    overhead, speed = [], []
    for name, n in steps.items():
        ref = side_by_side(name, n, "segment")
        fast = side_by_side(name, n, "fast")
        same = bool(np.array_equal(ref.pop("final_positions"), fast.pop("final_positions"),
                                   equal_nan=True))
        fast["same_trajectory_as_segment"] = same
        overhead.append(ref)
        speed.append(fast)
    scale = [time_steps("crowd1000", 20 if quick else 100),
             _in_fresh_process(time_steps, "crowd10000", 10 if quick else 30),
             _in_fresh_process(time_steps, "crowd10000", 10 if quick else 30, "fast",
                               [f"physics.max_overlap={DEFAULT_OVERLAP}"])]
    sweep = sweep_sample(sweep_runs or (4 if quick else 100))
    counts = [10, 30, 100, 300, 1000, 3000] + ([] if quick else [10000])
    growth = scaling(counts, 5 if quick else 30)
    return {"swarmphys": __version__, "pymunk": pymunk.version,
            "python": platform.python_version(), "machine": platform.machine(),
            "quick": quick, "targets": TARGETS, "overhead": overhead, "fast": speed,
            "scale": scale, "sweep": sweep, "scaling": growth, "rules": substep_rules(quick),
            "envs": env_overhead(quick), "irsim": irsim_comparison(quick),
            "small": small_step(quick), "map": map_walls(quick), "drives": drives(quick),
            "compiled": compiled_run(quick),
            "vector": vector_envs(quick),
            "startup": startup(quick)}


def _mark(ok: bool) -> str:
    return "ok" if ok else "MISSED"


def format_table(res: dict) -> str:
    t = res["targets"]
    out = [f"swarmphys {res['swarmphys']}, pymunk {res['pymunk']}, Python {res['python']} "
           f"({res['machine']}); CPU time of one thread" + (", --quick" if res["quick"] else ""),
           "", "1. overhead: swarmphys step (segment lidar) / bare engine "
           f"(target ≤ {t['overhead']:.2f}); last column: the same with the default fast lidar",
           f"   {'scenario':<11}{'robots':>7}{'steps':>6}{'ms/step':>9}{'bare ms':>9}"
           f"{'ratio':>7}  sync{'':8}{'fast':>6}"]
    for r, f in zip(res["overhead"], res["fast"]):
        out.append(f"   {r['scenario']:<11}{r['robots']:>7}{r['steps']:>6}{r['ms_per_step']:>9.3f}"
                   f"{r['bare_ms_per_step']:>9.3f}{r['ratio']:>7.2f}  {r['in_sync']!s:<5} "
                   f"{_mark(r['ratio'] <= t['overhead']):<7}{f['ratio']:>6.2f}")
    out += ["", f"2. fast lidar: bare engine / swarmphys step (target ≥ {t['fast_speedup']:.0f} "
            "on square9); same trajectory as the segment lidar",
            f"   {'scenario':<11}{'robots':>7}{'ms/step':>9}{'bare ms':>9}{'speedup':>8}  same"]
    for r in res["fast"]:
        sp = 1 / r["ratio"]
        mark = _mark(sp >= t["fast_speedup"]) if r["scenario"] == "square9" else ""
        out.append(f"   {r['scenario']:<11}{r['robots']:>7}{r['ms_per_step']:>9.3f}"
                   f"{r['bare_ms_per_step']:>9.3f}{sp:>8.2f}  {r['same_trajectory_as_segment']}"
                   f"  {mark}")
    out += ["", "3. scale (fast lidar, one core)"]
    for r, key in zip(res["scale"], ("steps_per_s_1000", "steps_per_s_10000")):
        out.append(f"   {r['scenario']:<11}{r['robots']:>7} robots {r['steps_per_second']:>8.1f} "
                   f"steps/s (target ≥ {t[key]:.0f})  {_mark(r['steps_per_second'] >= t[key])}"
                   f"   max_overlap {r['max_overlap']:g}, {r['mean_substeps']:.1f} substeps")
    if len(res["scale"]) > 2:
        r = res["scale"][2]
        out.append(f"   {r['scenario']:<11}{r['robots']:>7} robots {r['steps_per_second']:>8.1f} "
                   f"steps/s with the default max_overlap {r['max_overlap']:g}, "
                   f"{r['mean_substeps']:.1f} substeps")
    big = res["scale"][1]
    out.append(f"   peak memory with 10,000 robots: {big['peak_rss_mb']:.0f} MB "
               f"(target < {t['memory_mb_10000']:.0f})  "
               f"{_mark(big['peak_rss_mb'] < t['memory_mb_10000'])}")
    s = res["sweep"]
    how = (f"extrapolated from {s['runs']} random grid points" if s["extrapolated"]
           else "all 10,000 runs")
    out += ["", f"4. paper's sweep, 10,000 runs of square9, {s['jobs']} processes ({how})",
            f"   mean {s['mean_steps']:.0f} steps and {s['mean_cpu_ms_per_run']:.0f} ms CPU per run"
            f" (≤ 60 needed); end reasons {s['end_reasons']}",
            f"   estimate {s['estimated_minutes_cpu']:.1f} min from CPU time, "
            f"{s['estimated_minutes_wall']:.1f} min from wall time "
            f"(target ≤ {t['sweep_minutes']:.0f})  "
            f"{_mark(s['estimated_minutes_cpu'] <= t['sweep_minutes'])}"]
    g = res["scaling"]
    out += ["", "5. step time against robot count (fast lidar)",
            "   " + "  ".join(f"{r['robots']}: {r['ms_per_step']:.3g} ms" for r in g["rows"]),
            f"   log–log slope {g['slope']:.2f} over all counts"
            + (f", {g['slope_from_100']:.2f} from 100 robots up" if g["slope_from_100"] else ""),
            ""]
    out += format_rules(res.get("rules", []), t)
    out += format_envs(res.get("envs"), t)
    out += format_irsim(res.get("irsim"), t)
    out += format_small(res.get("small"))
    out += format_map(res.get("map"), t)
    out += format_drives(res.get("drives", []), t)
    out += format_compiled(res.get("compiled"), t)
    out += format_vector(res.get("vector"), t)
    out += format_startup(res.get("startup"))
    out += ["", "phase shares of a step (lidar / controller / physics / bookkeeping)"]
    for r in res["overhead"] + res["fast"] + res["scale"] + res.get("drives", []):
        p = r["phase_share"]
        out.append(f"   {r['scenario']:<11}{r['lidar']:<8} {p['lidar']:>4.0%} "
                   f"{p['controller']:>4.0%} {p['physics']:>4.0%} {p['bookkeeping']:>4.0%}")
    return "\n".join(out)


def format_envs(rows: list[dict] | None, t: dict) -> list[str]:
    """Section 7 of the table: the learning environments against Simulation.step."""
    if rows is None:
        return ["", "7. learning environments: not measured (pip install 'swarmphys[rl]')"]
    out = ["", f"7. learning environments: env step / Simulation.step, same commands (targets: "
           f"ParallelEnv ≤ {t['env_parallel']:.1f}×, SwarmEnv with 1,000 robots ≤ "
           f"{t['env_gym_1000']:.1f}×)",
           "   ratio: the median over steps of env / sim for the same step; totals: the ratio "
           "of the summed times",
           f"   {'scenario':<11}{'env':<10}{'robots':>7}{'steps':>6}{'sim ms':>9}{'env ms':>9}"
           f"{'ratio':>7}{'totals':>8}{'agent-steps/s':>15}"]
    for r in rows:
        goal = t["env_parallel"] if r["env"] == "parallel" else t["env_gym_1000"]
        out.append(f"   {r['scenario']:<11}{r['env']:<10}{r['robots']:>7}{r['steps']:>6}"
                   f"{r['sim_ms_per_step']:>9.3f}{r['env_ms_per_step']:>9.3f}{r['ratio']:>7.2f}"
                   f"{r['ratio_of_totals']:>8.2f}{r['agent_steps_per_second']:>15,.0f}  "
                   f"{_mark(r['ratio'] <= goal)}")
    return out


def format_drives(rows: list[dict], t: dict) -> list[str]:
    """Section 11 of the table: 1,000 steered robots."""
    if not rows:
        return []
    goal = t.get("steps_per_s_unicycle_1000", 100.0)
    out = ["", f"11. steered drives, 1,000 unicycles (target ≥ {goal:.0f} steps/s as shipped)"]
    for k, r in enumerate(rows):
        mark = f"  {_mark(r['steps_per_second'] >= goal)}" if k == 0 else ""
        out.append(f"   {r['scenario']:<21}{r['robots']:>6} robots {r['steps_per_second']:>8.1f} "
                   f"steps/s   max_overlap {r['max_overlap']:g}, {r['mean_substeps']:.1f} "
                   f"substeps{mark}")
    return out


def format_irsim(res: dict | None, t: dict) -> list[str]:
    """Section 8 of the table: IR-SIM against swarmphys on the perf9 world."""
    if res is None:
        return ["", "8. IR-SIM: not measured (pip install 'swarmphys[compare]')"]
    out = ["", f"8. IR-SIM {res['irsim']} / swarmphys, the perf9 world (square9), same commands, "
           f"each in blocks of 140 steps (target ≥ {t['irsim']:.0f}× with contacts; with "
           "stop, IR-SIM's robots halt at their first contact)",
           f"   {'IR-SIM collisions':<18}{'steps':>6}{'swarmphys ms':>13}{'IR-SIM ms':>10}"
           f"{'ratio':>8}{'end gap m':>10}"]
    for r in res["rows"]:
        out.append(f"   {r['collision_mode']:<18}{r['steps']:>6}{r['swarmphys_ms_per_step']:>13.3f}"
                   f"{r['irsim_ms_per_step']:>10.3f}{r['ratio']:>8.1f}{r['largest_end_gap_m']:>10.3f}"
                   + (f"  {_mark(r['ratio'] >= t['irsim'])}" if r["collision_mode"] == "contact"
                      else ""))
    return out


def format_small(res: dict | None) -> list[str]:
    """Section 9 of the table: a step's phases with the small-swarm step and without."""
    if res is None:
        return []
    out = ["", f"9. small-swarm step: {res['scenario']}, CPU µs per step (medians of "
           f"{res['runs']} fresh runs of {res['steps']} steps each way)",
           f"   {'step':<9}{'lidar':>8}{'control':>8}{'physics':>8}{'books':>8}{'total':>8}"]
    for key in ("general", "small"):
        r = res[key]
        p = r["phases_ms"]
        out.append(f"   {key:<9}" + "".join(f"{1000 * p[k]:>8.1f}" for k in
                                          ("lidar", "controller", "physics", "bookkeeping"))
                   + f"{1000 * r['ms_per_step']:>8.1f}")
    out.append(f"   {res['speedup']:.2f}× faster a step")
    return out


def format_rules(rows: list[dict], t: dict) -> list[str]:
    """Section 6 of the table: the substep rules side by side."""
    if not rows:
        return []
    out = [f"6. substep rule, closing vs speed, max_overlap {DEFAULT_OVERLAP:g} (targets: "
           f"crowd1000 ≥ {t['closing_1000']:.0f}×, crowd10000 ≥ {t['closing_10000']:.0f}×)",
           f"   {'scenario':<11}{'robots':>7}{'steps':>6}{'speed st/s':>11}{'substeps':>9}"
           f"{'closing st/s':>13}{'substeps':>9}{'ratio':>7}"]
    for r in rows:
        goal = t["closing_1000"] if r["robots"] <= 1000 else t["closing_10000"]
        sp, cl = r["speed"], r["closing"]
        out.append(f"   {r['scenario']:<11}{r['robots']:>7}{r['steps']:>6}"
                   f"{sp['steps_per_second']:>11.1f}{sp['mean_substeps']:>9.1f}"
                   f"{cl['steps_per_second']:>13.1f}{cl['mean_substeps']:>9.1f}"
                   f"{r['ratio']:>7.2f}  {_mark(r['ratio'] >= goal)}")
    return out


def plot_scaling(growth: dict, path: str, what: str | None = None) -> None:
    """Write the log–log plot of step time against robot count (needs matplotlib)."""
    try:
        import matplotlib
    except ImportError:
        raise SystemExit("the plot needs matplotlib: pip install 'swarmphys[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([r["robots"] for r in growth["rows"]], float)
    t = np.array([r["ms_per_step"] for r in growth["rows"]])
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.loglog(n, t, "o-", label="swarmphys step (fast lidar)")
    ref = t[-1] * n / n[-1]
    ax.loglog(n, ref, "--", color="grey", label="slope 1 (linear)")
    ax.set_xlabel("robots")
    ax.set_ylabel("CPU time per step (ms)")
    ax.set_title(f"measured slope {growth['slope']:.2f}"
                 + (f" ({growth['slope_from_100']:.2f} from 100 up)"
                    if growth["slope_from_100"] else ""))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    try:
        output.write_file(path, lambda tmp: fig.savefig(tmp, dpi=120), what)
    finally:
        plt.close(fig)


def json_ready(res: dict) -> dict:
    """``res`` with numpy scalars turned into plain floats."""
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v
    return clean(res)
