"""Issue 13's targets on a full-grid ``results.csv``, for chosen seeds, and the same
measures of the twin against itself: what a perfect model of a chaotic swarm could
reach against data that is one run per cell.

    python scripts/grid_targets.py grid/kinematic/results.csv --seeds 4-6
    python scripts/grid_targets.py grid/rigid/results.csv --seeds 4-6 --ceiling 1-6

``--seeds`` picks the runs the measures use (``4-6``, ``1,3``); fit seeds 1–3 were seen
by ``swarmphys calibrate`` on its 119 cells, so fresh seeds start at 4. The measures
are :func:`swarmphys.experiments.reproduce.fit.results_measures`, over every cell the
paper knows (39 listed, 8 251 zeros); ``claims_all_cells`` are the claims'
verdicts over every cell run (as ``reproduce`` gives them), ``claims_holding`` over
the known cells only.

``--ceiling SEEDS``: each seed ``s`` of SEEDS in turn plays the paper (its single run
per cell: "listed" where a robot arrived, a zero elsewhere, over the paper's known
region only, as the tables are) and the mean of the other seeds plays the model,
exactly as the targets compare ours with the paper. The mean over ``s`` of recall and
precision is what our own simulator reaches against one draw of itself: an upper
bound for any model against data made the paper's way, if the paper's simulator
scatters runs as ours does.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from swarmphys.errors import UsageError  # noqa: E402
from swarmphys.experiments.reproduce import read_reproduction  # noqa: E402
from swarmphys.experiments.reproduce.claims import check_claims  # noqa: E402
from swarmphys.experiments.reproduce.fit import ARRIVED, results_measures  # noqa: E402
from swarmphys.experiments.reproduce.paper import W1, W2, paper_cell  # noqa: E402


def seeds_arg(text: str) -> list[int]:
    """``4-6`` or ``1,3-4``: seeds ≥ 1 (ValueError, which argparse reports, on a range
    that runs down or a seed below 1)."""
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        lo, hi = int(a), int(b or a)
        if lo < 1 or hi < lo:
            raise ValueError(part)
        out.extend(range(lo, hi + 1))
    return out


def targets(df: pd.DataFrame, seeds: list[int]) -> dict:
    d = df[df["seed"].isin(seeds)]
    per_cell = d.groupby([W1, W2])["seed"].nunique()
    m = results_measures(d)
    m.pop("rows")
    verdicts = check_claims(d)
    m["claims_all_cells"] = {v.number: v.overall.holds for v in verdicts}
    m["claims_holding_per_seed"] = {v.number: [o.holds for o in v.per_seed] for v in verdicts}
    m["cells"] = int((per_cell == len(seeds)).sum())
    m["cells_short"] = int((per_cell < len(seeds)).sum())
    return m


def ceiling(df: pd.DataFrame, seeds: list[int]) -> dict:
    """Recall and precision of the mean of the other seeds against each seed's single run,
    over the cells the paper knows."""
    d = df[df["seed"].isin(seeds)]
    arrived = d.pivot_table(index=[W1, W2], columns="seed", values="arrived").dropna()
    arrived = arrived[[paper_cell(float(w1), float(w2)) is not None for w1, w2 in arrived.index]]
    recall, precision, listed = [], [], []
    for s in seeds:
        truth = arrived[s] >= 1
        ours = arrived.drop(columns=s).mean(axis=1) >= ARRIVED
        listed.append(int(truth.sum()))
        recall.append(float((truth & ours).sum() / truth.sum()) if truth.any() else np.nan)
        precision.append(float((truth & ours).sum() / ours.sum()) if ours.any() else np.nan)
    return {"seeds": seeds, "cells": len(arrived), "listed_per_draw": listed,
            "recall": float(np.nanmean(recall)), "precision": float(np.nanmean(precision)),
            "recall_each": recall, "precision_each": precision}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--seeds", type=seeds_arg, required=True)
    ap.add_argument("--ceiling", type=seeds_arg, default=None)
    args = ap.parse_args(argv)
    if args.ceiling is not None and len(set(args.ceiling)) < 2:
        ap.error("--ceiling: expected at least 2 seeds (one plays the paper, the others "
                 "the model)")
    try:
        df = read_reproduction(args.results)
    except UsageError as e:
        ap.error(str(e))
    absent = sorted((set(args.seeds) | set(args.ceiling or ())) - set(df["seed"]))
    if absent:
        ap.error(f"{args.results}: no run of seed(s) {', '.join(map(str, absent))}")
    out = {"targets": targets(df, args.seeds)}
    if args.ceiling:
        out["ceiling"] = ceiling(df, args.ceiling)
    print(json.dumps(out, indent=1, default=float))
    return out


if __name__ == "__main__":
    main()
