"""Every section of ``swarmphys bench``, run in order into one dict."""

from __future__ import annotations

import platform

import numpy as np
import pymunk

from ... import __version__
from ..startup import startup
from .common import DEFAULT_OVERLAP, TARGETS, _in_fresh_process
from .compiled import compiled_run
from .engine import side_by_side
from .envs import env_overhead
from .irsim import irsim_comparison
from .maps import map_walls
from .scale import scaling, time_steps
from .small_swarm import small_floor, small_step
from .steered import drives
from .substeps import substep_rules
from .sweep import sweep_sample
from .vector import vector_envs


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
            "small": small_step(quick), "small_floor": small_floor(quick),
            "map": map_walls(quick), "drives": drives(quick),
            "compiled": compiled_run(quick),
            "vector": vector_envs(quick),
            "startup": startup(quick)}
