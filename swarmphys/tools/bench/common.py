"""What every section of ``swarmphys bench`` shares: the clock, the targets, the
scenarios with their end rules lifted, a warm-up and a fresh process."""

from __future__ import annotations

import multiprocessing as mp
import time

from ...core.simulation import Simulation
from ...spec.loading import load_scenario
from ...spec.scenario import Physics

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
           "grid_seed_seconds": 60.0, "trial_seconds": 10.0, "irsim_compiled": 1000.0,
           "vector_agent_steps_256": 1_000_000.0, "small_floor": 1.3}

UNICYCLE = ["robots.drive={type: unicycle, max_angular_speed: 3.0, heading_gain: 4.0}",
            "robots.lidar.frame=robot"]
"""crowd1000_unicycle's drive and lidar frame, for crowd1000 as it ships otherwise."""


def scenario(name: str, overrides: list[str] = ()):
    return load_scenario(name, list(overrides))


def _endless(name: str, overrides: list[str] = ()):
    """The scenario with its end rules lifted, so a benchmark runs the steps it asks for."""
    return scenario(name, [*overrides, "max_steps=1000000", "stall.steps=1000000"])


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


def _in_fresh_process(fn, *args):
    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(fn, args)


def _mark(ok: bool) -> str:
    return "ok" if ok else "MISSED"
