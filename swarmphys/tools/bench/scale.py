"""Sections 3 and 5 of ``swarmphys bench``: steps/s and peak memory of the crowds,
and step time against robot count on a log–log scale."""

from __future__ import annotations

import resource

import numpy as np

from ...core.records.observers import PhaseTimer
from ...core.simulation import Simulation
from .common import CLOCK, DEFAULT_OVERLAP, _endless, _warm_up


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
