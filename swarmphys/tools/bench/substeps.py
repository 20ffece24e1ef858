"""Section 6 of ``swarmphys bench``: the substep rule ``closing`` against ``speed`` on
crowd1000 and crowd10000 at the default overlap bound."""

from __future__ import annotations

from .common import DEFAULT_OVERLAP, _in_fresh_process, _mark
from .scale import time_steps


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
