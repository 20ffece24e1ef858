"""Benchmarks behind ``swarmphys bench``: steps per second of the shipped
scenarios and how a step's time splits between lidar, controller
(behaviors and actuation), physics substeps and bookkeeping (leader,
events, arrivals, metrics)."""

from __future__ import annotations

import platform
import time
from pathlib import Path

import pymunk

from . import __version__
from .loading import load_scenario
from .simulation import Simulation

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def _scenario(name: str):
    return load_scenario(SCENARIOS / f"{name}.yaml")


def time_steps(scenario, steps: int, lidar: str = "segment") -> dict:
    """Run ``steps`` steps (the run's own end rules lifted) and time the phases."""
    sc = scenario.model_copy(update={"max_steps": steps + 1})
    sim = Simulation(sc, lidar=lidar)
    sim.end_reason = None
    t = time.perf_counter()
    n = 0
    while n < steps and sim.step():
        n += 1
    wall = time.perf_counter() - t
    return {
        "scenario": sc.name, "robots": sim.world.count, "steps": n, "lidar": lidar,
        "substeps_max": sim.max_substeps, "wall_s": wall,
        "steps_per_second": n / wall if wall > 0 else None,
        "ms_per_step": 1000 * wall / n if n else None,
        "phase_share": {k: v / sim.wall_time for k, v in sim.phase_times.items()},
    }


def run_benchmarks(quick: bool = False) -> dict:
    steps = {"square9": 300 if quick else 2000, "crowd100": 50 if quick else 300}
    rows = []
    for name, n in steps.items():
        rows.append(time_steps(_scenario(name), n))
    return {"swarmphys": __version__, "pymunk": pymunk.version,
            "python": platform.python_version(), "machine": platform.machine(),
            "results": rows}


def format_table(results: dict) -> str:
    head = f"swarmphys {results['swarmphys']}, pymunk {results['pymunk']}, " \
           f"Python {results['python']} ({results['machine']})"
    lines = [head, "",
             f"{'scenario':<12}{'robots':>7}{'steps':>7}{'steps/s':>10}{'ms/step':>9}"
             f"{'lidar':>8}{'ctrl':>7}{'phys':>7}{'book':>7}"]
    for r in results["results"]:
        s = r["phase_share"]
        lines.append(f"{r['scenario']:<12}{r['robots']:>7}{r['steps']:>7}"
                     f"{r['steps_per_second']:>10.0f}{r['ms_per_step']:>9.3f}"
                     f"{s['lidar']:>8.0%}{s['controller']:>7.0%}{s['physics']:>7.0%}"
                     f"{s['bookkeeping']:>7.0%}")
    return "\n".join(lines)
