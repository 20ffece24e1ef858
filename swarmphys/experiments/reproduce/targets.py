"""Issue 21's targets table, from per-seed results on seeds a fit never saw and, beside
them, what the per-cell summaries of the fit's own seeds support.

The doc's table (docs/guide/reproduction.md, "Targets on fresh seeds") is
:func:`targets_markdown` of the assets in ``docs/assets/reproduction/fresh/`` and
``docs/assets/reproduction/calibrated/cells_*.csv.gz``; a test regenerates it and
compares, so every number in it comes from a file.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from .claims import check_claims
from .paper import TABLE_1, TABLE_1_MEAN, TABLE_2, W1, W2, paper_cell
from .scoring import PAPER_ARRIVAL_CELLS, RHO_MIN_CELLS, _rho, score

ASSET_COLUMNS = [W1, W2, "seed", "arrived", "last_arrival_step", "robot_robot_episodes",
                 "status"]
"""The columns kept in ``docs/assets/reproduction/fresh/runs_<model>.csv.gz``."""
CLAIMS_NOT_MEASURED = {
    4: "needs Figure 8's w1 range (to 10) at w2 ≤ 1.5; the runs have w1 ≤ 1 there",
    7: "needs robot_robot_moving_episodes (moving robots apart from wrecks)",
}
"""Claims the fresh grid (the band and w1, w2 ≤ 1) cannot decide, and why."""


def slim(df: pd.DataFrame) -> pd.DataFrame:
    """The asset's columns of a results table, sorted (w1, w2, seed)."""
    return df[ASSET_COLUMNS].sort_values([W1, W2, "seed"]).reset_index(drop=True)


def fresh_measures(df: pd.DataFrame) -> dict[str, Any]:
    """The targets' measures of per-seed runs (:func:`.scoring.score`, and the claims'
    per-seed verdicts)."""
    s = score(df)
    verdicts = {v.number: v for v in check_claims(df)}
    return {"arrival_cells": s["arrival_cells"], "mae": s["measures"]["mae"],
            "table_1_mean": s["table_1_mean"], "rho": s["steps"]["rho"],
            "rho_cells": s["steps"]["rho_cells"], "steps_err": s["steps"]["steps_err"],
            "claim_5": s["claim_5"], "ll": s["ll"], "ll_interval": s["ll_interval"],
            "ceiling": s["ceiling"], "cells": s["cells"], "seeds": s["seeds"],
            "claims": {n: (v.seeds_holding, len(v.per_seed) or 1,
                           any(o.holds is not None for o in (v.per_seed or [v.overall])))
                       for n, v in verdicts.items()}}


def summary_measures(cells: pd.DataFrame) -> dict[str, Any]:
    """What a per-cell summary over seeds (``tables.our_cells``: mean arrivals, seeds
    with an arrival, seeds, median steps) supports: the mean arrival cells per draw
    (not their maximum), mae, Table 1's mean, ρ(w2, steps) and the steps error. The
    log-likelihood, its bootstrap and the per-seed claims need per-seed runs."""
    known = cells[[paper_cell(a, b) is not None for a, b in zip(cells["w1"], cells["w2"])]]
    seeds = int(known["seeds"].max())
    idx = {(r.w1, r.w2): r for r in known.itertuples(index=False)}
    listed = [*TABLE_1, *TABLE_2]
    mae = float(np.mean([abs(idx[(r.w1, r.w2)].arrived_mean - r.arrived) for r in listed]))
    t1 = float(np.mean([idx[(r.w1, r.w2)].arrived_mean for r in TABLE_1]))
    t2 = [(r.w2, idx[(r.w1, r.w2)].steps_median) for r in TABLE_2
          if math.isfinite(idx[(r.w1, r.w2)].steps_median)]
    rho = _rho(*zip(*t2)) if len(t2) >= RHO_MIN_CELLS else math.nan
    errs = [abs(idx[(r.w1, r.w2)].steps_median - r.steps) / r.steps for r in listed
            if math.isfinite(idx[(r.w1, r.w2)].steps_median)]
    return {"arrival_cells_mean": float(known["seeds_arrived"].sum() / seeds), "mae": mae,
            "table_1_mean": t1, "rho": rho, "steps_err": float(np.median(errs)),
            "seeds": seeds}


def _n(x, fmt: str) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def _met(ok: bool) -> str:
    return " ✓" if ok else " ✗"


def targets_markdown(fresh: dict[str, pd.DataFrame],
                     summaries: dict[str, pd.DataFrame]) -> str:
    """The targets table: per model, the fresh seeds' value (✓/✗ against the target),
    and the fit seeds' value from the summary where it supports one."""
    f = {m: fresh_measures(df) for m, df in fresh.items()}
    s = {m: summary_measures(c) for m, c in summaries.items()}
    models = list(fresh)
    seeds = {m: f[m]["seeds"] for m in models}
    head = "| measure | target kinematic / rigid | " + " | ".join(
        f"{m}: fresh seeds {seeds[m][0]}–{seeds[m][-1]} | {m}: fit seeds 1–"
        f"{s[m]['seeds']} (summary)" for m in models) + " |"
    lines = [head, "|---|---|" + "---:|---:|" * len(models)]

    def row(label, target, fresh_cell, summary_cell):
        cells = []
        for m in models:
            cells += [fresh_cell(m), summary_cell(m)]
        lines.append(f"| {label} | {target} | " + " | ".join(cells) + " |")

    def ac(m):
        a = f[m]["arrival_cells"]
        return (f"mean {a['mean']:.1f}, max {a['max']}{_met(a['max'] <= 78)}")
    row(f"arrival cells in one draw (paper {PAPER_ARRIVAL_CELLS})", "≤ 78 / ≤ 78", ac,
        lambda m: f"mean {s[m]['arrival_cells_mean']:.1f}")
    limit = {"kinematic": 1.2, "rigid": 1.0}
    row("mean \\|arrivals − paper\\|, 39 listed cells", "≤ 1.2 / ≤ 1.0",
        lambda m: f"{f[m]['mae']:.2f}{_met(f[m]['mae'] <= limit.get(m, 1.0))}",
        lambda m: f"{s[m]['mae']:.2f}")
    row("Table 1 mean arrivals (paper 4.62)", "within 1.0",
        lambda m: f"{f[m]['table_1_mean']:.2f}"
                  f"{_met(abs(f[m]['table_1_mean'] - TABLE_1_MEAN) <= 1.0)}",
        lambda m: f"{s[m]['table_1_mean']:.2f}")
    row("ρ(w2, steps), Table 2's 23 cells (paper −0.97)", "≤ −0.8",
        lambda m: (f"{f[m]['rho']:.2f}{_met(f[m]['rho'] <= -0.8)}"
                   if math.isfinite(f[m]["rho"]) else
                   f"not reported ({f[m]['rho_cells']} of 23 cells arrive) ✗"),
        lambda m: _n(s[m]["rho"], "{:.2f}"))
    steps_limit = {"kinematic": 0.10, "rigid": 0.15}
    row("median \\|steps − paper\\| / paper, listed cells", "≤ 10 % / ≤ 15 %",
        lambda m: f"{f[m]['steps_err']:.1%}{_met(f[m]['steps_err'] <= steps_limit.get(m, .1))}",
        lambda m: f"{s[m]['steps_err']:.1%}")
    row("runs with an arrival at w1 < 0.3 (claim 5)", "0",
        lambda m: f"{f[m]['claim_5']['with_arrival']} of {f[m]['claim_5']['runs']}"
                  f"{_met(f[m]['claim_5']['with_arrival'] == 0)}",
        lambda m: "–")
    row("log-likelihood of the paper's table (95 % bootstrap over seeds)", "–",
        lambda m: f"{f[m]['ll']:.1f} ({f[m]['ll_interval'][0]:.1f} … "
                  f"{f[m]['ll_interval'][1]:.1f})",
        lambda m: "needs per-seed runs")
    row("ceiling: a held-out seed of the model / the paper, same distribution", "–",
        lambda m: f"{f[m]['ceiling']['own_mean']:.1f} / {f[m]['ceiling']['paper_mean']:.1f}",
        lambda m: "needs per-seed runs")
    for n in range(1, 8):
        def claim(m, n=n):
            if n in CLAIMS_NOT_MEASURED:
                return "not measured"
            held, of, decided = f[m]["claims"][n]
            if not decided:
                return "not testable on these cells"
            return f"{held}/{of} seeds{_met(held >= 4)}"
        row(f"claim {n} holds", "≥ 4 of 5 seeds", claim, lambda m: "needs per-seed runs")
    cells = {f[m]["cells"] for m in models}
    lines += ["", f"Fresh seeds: {' and '.join(str(c) for c in sorted(cells))} known cells "
                  "run per model (the band w1 = 6–10 × w2 = 2–3.5 and the block w1, w2 = "
                  "0.1–1); ✓ / ✗: the target met or missed. Claims "
              + ", ".join(f"{n} ({why})" for n, why in CLAIMS_NOT_MEASURED.items())
              + " are not measured."]
    return "\n".join(lines) + "\n"


def paper_rows_markdown(fresh: dict[str, pd.DataFrame], number: int) -> str:
    """Table ``number``'s listed rows with each model's fresh-seed numbers beside the
    paper's (:func:`.tables.side_by_side_markdown` on the paper's rows only)."""
    from .tables import side_by_side, side_by_side_markdown

    table = side_by_side(fresh, number)
    text = side_by_side_markdown(table[table["paper_arrived"] > 0].reset_index(drop=True),
                                 number, list(fresh))
    head, _, rest = text.partition("\n")
    return head.split(" (")[0] + " (the paper's listed rows, fresh seeds)\n" + rest
