"""How far a scenario is from the paper's data: runs on the paper's known cells
(:func:`.paper.known_cells`, listed rows and implied zeros) and the measures and
loss that ``swarmphys calibrate`` minimises and ``scripts/calibration_study.py``
prints.

Measures (issue 13's targets), over the evaluated cells and seeds:

- ``mae``: mean over the listed cells of |mean arrivals over seeds − paper|, robots;
- ``zero_mean``: mean arrivals over the zero cells, robots;
- ``recall``: listed cells where we have an arrival (mean ≥ 0.5 robots) / listed;
- ``precision``: of the evaluated cells where we have an arrival, those listed;
- ``steps_err``: median over listed cells with an arrival of
  |median last-arrival step − paper| / paper;
- ``claims_missed``: the paper's claims that do not hold on these runs, as a
  fraction of those the runs can decide (:func:`.claims.check_claims`).

:func:`loss` = ``mae + zero_mean + steps_err + claims_missed``: robots of error
on the listed cells, robots wrongly arriving on the zeros, the steps' relative
error, and the share of decidable claims missed, each weighted 1 (weights are
an argument). ``steps_err`` is 1 when no listed cell has an arrival.
"""

from __future__ import annotations

import csv
import math
import statistics
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from ...errors import UsageError
from .paper import W1, W2, KnownCell, listed_cells, zero_cells

WEIGHTS = {"mae": 1.0, "zero_mean": 1.0, "steps_err": 1.0, "claims_missed": 1.0}
"""Weight of each measure in :func:`loss`."""
ARRIVED = 0.5
"""A cell "has an arrival" when its mean over seeds reaches this many robots."""


def zero_sample(n: int) -> list[KnownCell]:
    """The unlisted Table 1 cells at w2 ≤ 0.3 (the zeros next to the listed ones),
    then cells drawn from the other zeros with a fixed generator: ``n`` in all
    (at least the 8 near ones)."""
    zeros = zero_cells()
    near = [c for c in zeros if c.w1 <= 1.0 and c.w2 <= 0.3 and c.w1 >= 0.3]
    rest = [c for c in zeros if c not in near]
    pick = np.random.default_rng(0).choice(len(rest), size=max(0, n - len(near)),
                                           replace=False)
    return near + [rest[i] for i in sorted(pick)]


def paper_fit_cells(zeros: int = 40) -> list[KnownCell]:
    """The 39 listed cells and :func:`zero_sample` (``zeros``) of the implied zeros."""
    return listed_cells() + zero_sample(zeros)


def read_cells(path: str) -> list[KnownCell]:
    """Known cells from a CSV with columns ``w1, w2, arrived, steps`` (``steps``
    empty where nobody arrived; means over seeds may be fractional): data to fit
    other than the paper's."""
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as e:
        raise UsageError(f"--data {path}: {e.strerror}") from None
    out = []
    for i, r in enumerate(rows, start=2):
        try:
            steps = r["steps"].strip() if r.get("steps") is not None else ""
            out.append(KnownCell(float(r["w1"]), float(r["w2"]), _number(r["arrived"]),
                                 _number(steps) if steps else None, "data"))
        except (KeyError, TypeError, ValueError, AttributeError):
            raise UsageError(f"{path}, line {i}: expected columns w1, w2, arrived, steps "
                             f"(numbers; steps may be empty), found {dict(r)}") from None
    if not out:
        raise UsageError(f"{path}: no cells (expected a header w1,w2,arrived,steps and rows)")
    return out


def run_cells(data: dict, overrides: Sequence[str], cells: Sequence[KnownCell], seed: int,
              jobs: int = 1) -> list[dict[str, Any]]:
    """One run per cell at ``seed``: the metrics of :func:`swarmphys.sweep.run_one`
    for ``data`` with ``overrides`` and the cell's weights."""
    from ..sweep import run_one

    args = [(i, data, (*overrides, f"{W1}={c.w1}", f"{W2}={c.w2}"), seed)
            for i, c in enumerate(cells)]
    if jobs <= 1:
        return [run_one(*a)[1] for a in args]
    import os
    from concurrent.futures import ProcessPoolExecutor

    from ..sweep.executors import _init_worker  # Ctrl-C is the parent's: no worker tracebacks

    with ProcessPoolExecutor(jobs, initializer=_init_worker, initargs=(os.getpid(),)) as pool:
        return [m for _, m in pool.map(run_one, *zip(*args))]


def evaluate(data: dict, overrides: Sequence[str], cells: Sequence[KnownCell],
             seeds: Iterable[int], *, jobs: int = 1,
             after_seed: Callable[[int, dict], None] | None = None) -> dict[str, Any]:
    """Run every cell at every seed and return :func:`measures` (with ``rows``).
    ``after_seed(i, measures)`` is called after each seed with the measures so far
    (pruning, progress); it may raise to stop."""
    runs: list[list[dict]] = [[] for _ in cells]
    seeds = list(seeds)
    for i, seed in enumerate(seeds):
        for cell_runs, m in zip(runs, run_cells(data, overrides, cells, seed, jobs)):
            cell_runs.append({**m, "seed": seed})
        if after_seed is not None:
            after_seed(i, measures(cells, runs))
    return measures(cells, runs)


def measures(cells: Sequence[KnownCell], runs: Sequence[Sequence[dict]]) -> dict[str, Any]:
    """The measures of the module docstring from each cell's runs (metrics dicts)."""
    rows = []
    for c, rs in zip(cells, runs):
        steps = [m["last_arrival_step"] for m in rs if m["last_arrival_step"] is not None]
        rows.append({"w1": c.w1, "w2": c.w2, "paper": c.arrived, "paper_steps": c.steps,
                     "listed": c.steps is not None, "arrived": [m["arrived"] for m in rs],
                     "steps": statistics.median(steps) if steps else None})
    listed = [r for r in rows if r["listed"]]
    zeros = [r for r in rows if not r["listed"]]
    ours = [r for r in rows if np.mean(r["arrived"]) >= ARRIVED]
    errs = [abs(r["steps"] - r["paper_steps"]) / r["paper_steps"] for r in listed
            if r["steps"] is not None]
    out = {
        "mae": _mean([abs(np.mean(r["arrived"]) - r["paper"]) for r in listed]),
        "zero_mean": _mean([np.mean(r["arrived"]) for r in zeros]),
        "recall": (sum(1 for r in listed if r in ours) / len(listed)) if listed else math.nan,
        "precision": (sum(1 for r in ours if r["listed"]) / len(ours)) if ours else math.nan,
        "steps_err": float(np.median(errs)) if errs else (1.0 if listed else math.nan),
        "seeds": len(runs[0]) if runs else 0,
    }
    out.update(_claims(cells, runs))
    out["rows"] = rows
    return out


def _claims(cells: Sequence[KnownCell], runs: Sequence[Sequence[dict]]) -> dict[str, Any]:
    import pandas as pd

    from .claims import check_claims

    df = pd.DataFrame([{W1: c.w1, W2: c.w2, "seed": m["seed"], "arrived": m["arrived"],
                        "last_arrival_step": m["last_arrival_step"],
                        "robot_robot_episodes": m["robot_robot_episodes"]}
                       for c, rs in zip(cells, runs) for m in rs])
    decided = [v.overall.holds for v in check_claims(df) if v.overall.holds is not None]
    return {"claims_decided": len(decided), "claims_holding": sum(decided),
            "claims_missed": (1 - sum(decided) / len(decided)) if decided else 0.0}


def results_measures(df) -> dict[str, Any]:
    """:func:`measures` of a results table (``reproduce``'s ``results.csv``, any
    grid): over the grid cells whose paper value is known (:func:`.paper.paper_cell`),
    each with all its seeds' runs; cells the paper does not know are left out."""
    from .paper import paper_cell

    cells, runs = [], []
    keep = ("arrived", "last_arrival_step", "robot_robot_episodes", "seed")
    for (w1, w2), g in df.groupby([W1, W2], sort=True):
        c = paper_cell(float(w1), float(w2))
        if c is None:
            continue
        cells.append(c)
        runs.append([{k: (None if k == "last_arrival_step" and _missing(v) else v)
                      for k, v in zip(keep, row)} for row in g[list(keep)].itertuples(
                          index=False)])
    if not cells:
        raise UsageError("no cell of these results is one the paper's tables know")
    return measures(cells, runs)


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def loss(m: dict[str, Any], weights: dict[str, float] = WEIGHTS) -> float:
    """Σ weight × measure over :data:`WEIGHTS`' measures (a NaN measure, e.g. no
    zero cells evaluated, counts 0)."""
    return float(sum(w * (0.0 if math.isnan(m[k]) else m[k]) for k, w in weights.items()))


def _number(text: str) -> float | int:
    v = float(text)
    if not math.isfinite(v) or v < 0:
        raise ValueError(text)
    return int(v) if v.is_integer() else v


def _mean(v: list) -> float:
    return float(np.mean(v)) if v else math.nan
