"""Section 9 of ``swarmphys bench``: square9's phases through the small-swarm step
(:mod:`swarmphys.core.small`) and through the general step, fresh runs alternating."""

from __future__ import annotations

import numpy as np

from ...core.observers import PhaseTimer
from ...core.simulation import Simulation
from .common import CLOCK, WHOLE_SWARM_STEPS, _endless, _warm_up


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
