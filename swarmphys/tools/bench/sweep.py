"""Section 4 of ``swarmphys bench``: the paper's sweep (w1, w2 ∈ 0.1..10, 10,000 runs
of square9) with two processes, extrapolated from a sample of grid points."""

from __future__ import annotations

import multiprocessing as mp
import time

import numpy as np

from ...core.simulation import Simulation
from .common import CLOCK, SWEEP_VALUES, scenario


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
