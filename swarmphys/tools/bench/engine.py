"""Sections 1 and 2 of ``swarmphys bench``: a swarmphys step against the bare engine
doing the same work in the same world (:class:`BareEngine`), with the reference
``segment`` lidar and with the ``fast`` one."""

from __future__ import annotations

import numpy as np

from ...core.physics.world import build_world
from ...core.records.observers import PhaseTimer
from ...core.simulation import Simulation
from ...core.swarm.faults import apply_to_world
from ...sensing.lidar import robot_filter
from ...sensing.observations import ray_directions
from ...spec.seeding import generator
from .common import CLOCK, WHOLE_SWARM_STEPS, _endless, _warm_up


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
        step, each with its meaning in the world
        (:func:`swarmphys.core.swarm.faults.apply_to_world`)."""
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
