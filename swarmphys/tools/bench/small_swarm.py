"""Section 9 of ``swarmphys bench``: square9's phases through the small-swarm step
(:mod:`swarmphys.core.paths.small`) and through the general step, fresh runs alternating;
and the rigid paper runs on it against the bare engine with the same substeps."""

from __future__ import annotations

import numpy as np

from ...core.records.observers import PhaseTimer
from ...core.simulation import Simulation
from .common import CLOCK, WHOLE_SWARM_STEPS, _endless, _mark, _warm_up, scenario
from .engine import BareEngine


def phase_run(sc, steps: int, small_step: bool) -> dict:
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
            runs[way].append(phase_run(sc, steps, way))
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


FLOOR_SCENARIOS = ("paper/calibrated_rigid", "paper/square9")
"""The rigid paper runs whose small step section 9 sets against the bare engine."""


def _clock_cost(samples: int = 20000) -> float:
    """CPU s one :data:`CLOCK` reading adds to a timed interval (subtracted from the
    short intervals of :func:`small_floor`, a few µs each)."""
    c0 = CLOCK()
    for _ in range(samples):
        CLOCK()
    return (CLOCK() - c0) / samples


def _against_bare(sc, cost: float) -> dict:
    """One whole run of ``sc`` on the small step, each step followed by its bare twin's
    (:class:`BareEngine`'s world, fed the same commands): CPU s of the steps, of the
    twin's ``space.step`` substeps (the floor), of its batch write of the commands
    (``World.set_targets``) and of its batch read of the state after (``positions``)."""
    sim = Simulation(sc, step="small")
    bare = BareEngine(sim)
    w = bare.world
    t = dict.fromkeys(("step", "bare", "write", "read"), 0.0)
    n = substeps = 0
    while True:
        c = CLOCK()
        running = sim.step()
        t["step"] += CLOCK() - c - cost
        if sim.steps == n:
            break
        n += 1
        substeps += sim.substeps
        bare.follow(sim, before=True)
        scan = sim.last_scan
        c = CLOCK()
        w.set_targets(scan.robots, scan.command)
        t["write"] += CLOCK() - c - cost
        step, h = w.space.step, bare.dt / sim.substeps
        c = CLOCK()
        for _ in range(sim.substeps):
            step(h)
        t["bare"] += CLOCK() - c - cost
        w.step(h, 0)   # no substep: drops the cached state, as a step does
        c = CLOCK()
        w.positions()
        t["read"] += CLOCK() - c - cost
        bare.follow(sim, before=False)
        if not running:
            break
    same = bool(np.array_equal(w.positions(), sim.world.positions(), equal_nan=True))
    return {"steps": n, "substeps": substeps, "times": t, "in_sync": same}


def small_floor(quick: bool = False, names: tuple[str, ...] = FLOOR_SCENARIOS) -> list[dict]:
    """Section 9, the rigid paper runs (issue 22 item 4): CPU µs a step of the small step
    against the bare engine with the same substeps, in whole runs alternating with
    ``PhaseTimer`` runs that split the step into its groups of phases."""
    cost = _clock_cost()
    out = []
    for name in names:
        sc = scenario(name)
        _warm_up(sc, "fast")
        total = dict.fromkeys(("step", "bare", "write", "read"), 0.0)
        phases = dict.fromkeys(("lidar", "controller", "physics", "bookkeeping"), 0.0)
        n = substeps = timed = 0
        in_sync = True
        for _ in range(1 if quick else 4):
            r = _against_bare(sc, cost)
            n += r["steps"]
            substeps += r["substeps"]
            in_sync &= r["in_sync"]
            for k, v in r["times"].items():
                total[k] += v
            timer = PhaseTimer(CLOCK)
            sim = Simulation(sc, step="small", timer=timer).run()
            timed += sim.steps
            for k, v in timer.times.items():
                phases[k] += v
        us = {k: 1e6 * v / n for k, v in total.items()}
        out.append({"scenario": name, "steps": n, "mean_substeps": substeps / n,
                    "us_per_step": us, "ratio": us["step"] / us["bare"],
                    "ratio_with_io": us["step"] / (us["bare"] + us["write"] + us["read"]),
                    "in_sync": in_sync,
                    "phases_us": {k: 1e6 * v / timed for k, v in phases.items()}})
    return out


def format_floor(rows: list[dict] | None, t: dict) -> list[str]:
    """Section 9, the rigid paper runs: the small step against the bare engine."""
    if not rows:
        return []
    out = [f"   rigid paper runs, small step vs bare pymunk with the same substeps (CPU µs "
           f"a step, whole runs; target ≤ {t['small_floor']:g}×):",
           f"   {'scenario':<24}{'steps':>7}{'subst':>6}{'step':>7}{'bare':>7}{'ratio':>7}"
           f"{'write':>7}{'read':>7}{'w/ io':>7}  sync"]
    for r in rows:
        u = r["us_per_step"]
        out.append(f"   {r['scenario']:<24}{r['steps']:>7}{r['mean_substeps']:>6.2f}"
                   f"{u['step']:>7.1f}{u['bare']:>7.1f}{r['ratio']:>6.2f}×{u['write']:>7.1f}"
                   f"{u['read']:>7.1f}{r['ratio_with_io']:>6.2f}×  {r['in_sync']}  "
                   f"{_mark(r['ratio'] <= t['small_floor'])}")
        p = r["phases_us"]
        out.append("      phases (PhaseTimer): " + ", ".join(
            f"{k} {p[k]:.1f}" for k in ("lidar", "controller", "physics", "bookkeeping")))
    return out
