"""The scoring rule and the statistics a referee asks for, from any results table of
``reproduce`` (docs/guide/reproduction.md, "The scoring rule").

The paper's tables are one draw per cell; a model is a distribution per cell. So the
score is the **log-likelihood of the paper's table** under the model's per-cell
distribution of arrivals (counts 0 … 9), summed over the cells the paper knows
(:func:`.paper.known_cells`: its 39 listed rows and the 8 251 zeros they imply) that
the results ran:

    p_c(k) = (n_c(k) + α) / (S_c + 10 α),      LL = Σ_c log p_c(paper_c)

with ``n_c(k)`` the seeds of cell c in which k robots arrived, ``S_c`` its seeds and
α = :data:`ALPHA` (add-α smoothing, pinned). Seeds are shared by all cells (seed s is
the same start jitter everywhere), so the interval comes from a **bootstrap over
seeds**: each of :data:`BOOTSTRAP` resamples draws the seeds with replacement, the
same draw for every cell. The **ceiling** scores the model against itself the same
way: each seed in turn plays the paper (its one run per cell) under the distribution
of the other seeds, and the paper is scored under that same leave-one-out
distribution beside it, so both sides have the same smoothing.

Beside the score: arrival cells in one draw over the known region (per seed: cells
where at least one robot arrived; mean, min and max over seeds, paper 39); Spearman
ρ(w2, steps) over Table 2's 23 listed cells from each cell's median steps over seeds
(reported only when the model arrives in at least :data:`RHO_MIN_CELLS` of them;
paper −0.97) with the per-cell steps error; Table 1's mean arrivals (paper 4.62);
runs with an arrival at w1 < 0.3 (claim 5); and :func:`.fit.results_measures`' mae,
zeros, recall, precision and steps error.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from ...errors import UsageError
from .paper import ROBOTS, TABLE_1, TABLE_2, W1, W2, paper_cell

ALPHA = 0.1
"""Add-α pseudo-count per arrival count 0 … 9: 10 α = 1, one seed's worth in all (the
Perks prior, α = 1/K for K = 10 outcomes). A count the model never produced in S seeds
costs log(0.1 / (S + 1)) (−3.7 at S = 3), finite; a zero the model always gives costs
log((S + 0.1) / (S + 1)) (−0.26 at S = 3, −0.16 at S = 5). A larger α (Jeffreys' 0.5)
would put half the mass of a 3-seed cell on counts never seen and make every zero
cell cost −0.83, so that the 8 251 zeros swamp the 39 rows."""
BOOTSTRAP = 2000
"""Bootstrap resamples of the seeds for the score's interval."""
CHUNK = 200
"""Resamples scored at once (memory: cells × CHUNK floats a temporary)."""
LEVEL = 0.95
"""The interval's coverage (percentile bootstrap)."""
RHO_MIN_CELLS = 18
"""ρ(w2, steps) on Table 2's 23 cells needs the model's arrivals in this many."""
PAPER_RHO = -0.97
"""The paper's own ρ(w2, steps) over Table 2's 23 rows (computed from TABLE_2; checked
in the tests)."""
PAPER_ARRIVAL_CELLS = len(TABLE_1) + len(TABLE_2)
"""The paper's arrival cells in its one draw over the known region: 39."""
CLAIM_5_W1 = 0.3
COUNTS = ROBOTS + 1
"""Arrival counts 0 … 9."""


def known_runs(df: pd.DataFrame) -> pd.DataFrame:
    """The runs of ``df`` at cells the paper knows, with ``paper`` (its count) and
    ``listed`` columns; the weights rounded to the grid's tenths."""
    keep = []
    for (w1, w2) in df[[W1, W2]].drop_duplicates().itertuples(index=False):
        c = paper_cell(float(w1), float(w2))
        if c is not None:
            keep.append((w1, w2, c.w1, c.w2, c.arrived, c.steps is not None, c.steps))
    if not keep:
        raise UsageError("no cell of these results is one the paper's tables know")
    cells = pd.DataFrame(keep, columns=[W1, W2, "w1", "w2", "paper", "listed", "paper_steps"])
    return df.merge(cells, on=[W1, W2])


def arrival_matrix(df: pd.DataFrame) -> tuple[pd.DataFrame, np.ndarray, list[int]]:
    """(cells, X, seeds): one row per known cell (w1, w2, paper, listed, paper_steps),
    ``X[c, s]`` the robots arrived in cell c at seed s (NaN: not run)."""
    runs = known_runs(df)
    x = runs.pivot_table(index=["w1", "w2"], columns="seed", values="arrived", aggfunc="last")
    cells = (runs.drop_duplicates(["w1", "w2"]).set_index(["w1", "w2"])
             .loc[x.index, ["paper", "listed", "paper_steps"]].reset_index())
    return cells, x.to_numpy(float), [int(s) for s in x.columns]


def log_likelihood(x: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None,
                   alpha: float = ALPHA) -> np.ndarray:
    """Σ_c log p_c(y_c), p_c the add-α distribution of row c of ``x`` (cells × seeds,
    NaN not run) with seed ``s`` counted ``weights[..., s]`` times (default once);
    ``weights`` (B × seeds) gives B scores at once. Cells with no weighted run are
    left out (a resample that drew none of a cell's seeds)."""
    ran = np.isfinite(x)
    match = (ran & (x == y[:, None])).astype(float)
    w = np.ones((1, x.shape[1])) if weights is None else np.atleast_2d(weights).astype(float)
    num = match @ w.T                         # cells × B: weighted seeds with count y_c
    den = ran.astype(float) @ w.T             # cells × B: weighted seeds run
    p = (num + alpha) / (den + COUNTS * alpha)
    ll = np.where(den > 0, np.log(p), 0.0).sum(axis=0)
    return ll if weights is not None and np.ndim(weights) == 2 else ll[0]


def bootstrap(x: np.ndarray, y: np.ndarray, n: int = BOOTSTRAP, level: float = LEVEL,
              seed: int = 0, alpha: float = ALPHA) -> tuple[float, float]:
    """Percentile interval of :func:`log_likelihood` over ``n`` resamples of the seeds
    (columns of ``x``) with replacement, the same resample for every cell."""
    k = x.shape[1]
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, k, size=(n, k))
    weights = np.zeros((n, k))
    np.add.at(weights, (np.arange(n)[:, None], draws), 1.0)
    ll = np.concatenate([log_likelihood(x, y, weights[i:i + CHUNK], alpha)
                         for i in range(0, n, CHUNK)])
    lo, hi = np.quantile(ll, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


def ceiling(x: np.ndarray, y: np.ndarray, seeds: list[int], alpha: float = ALPHA
            ) -> dict[str, Any]:
    """Each seed held out in turn: its own draw (where it ran) scored under the other
    seeds' distribution, and the paper scored under the same distribution, over the
    cells that seed ran."""
    own, paper = [], []
    for j in range(len(seeds)):
        ran = np.isfinite(x[:, j])
        rest = np.delete(x[ran], j, axis=1)
        own.append(float(log_likelihood(rest, x[ran, j], alpha=alpha)))
        paper.append(float(log_likelihood(rest, y[ran], alpha=alpha)))
    return {"seeds": list(seeds), "own": own, "paper": paper,
            "own_mean": float(np.mean(own)), "paper_mean": float(np.mean(paper))}


def arrival_cells(x: np.ndarray, seeds: list[int]) -> dict[str, Any]:
    """Per seed, the known cells run with at least one arrival (one draw's count)."""
    per = [int(np.nansum(x[:, j] >= 1)) for j in range(len(seeds))]
    return {"per_seed": dict(zip(seeds, per)), "mean": float(np.mean(per)),
            "min": int(min(per)), "max": int(max(per)), "paper": PAPER_ARRIVAL_CELLS}


def _rho(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan
    return float(spearmanr(x, y).statistic)


def steps_statistics(df: pd.DataFrame) -> dict[str, Any]:
    """Median steps over seeds (runs with an arrival) on the listed cells; ρ(w2, steps)
    over Table 2's 23 cells and the per-cell relative steps error."""
    runs = known_runs(df)
    runs = runs[runs["listed"]]
    med = (runs.assign(_s=pd.to_numeric(runs["last_arrival_step"], errors="coerce"))
           .groupby(["w1", "w2"])["_s"].median())
    rows = []
    for table, source in ((TABLE_1, 1), (TABLE_2, 2)):
        for r in table:
            m = med.get((r.w1, r.w2), math.nan)
            ran = (r.w1, r.w2) in med.index
            rows.append({"table": source, "w1": r.w1, "w2": r.w2, "paper_steps": r.steps,
                         "ran": ran, "steps_median": float(m),
                         "error": abs(m - r.steps) / r.steps if math.isfinite(m) else math.nan})
    per = pd.DataFrame(rows)
    t2 = per[per["table"] == 2]
    arrived = t2[np.isfinite(t2["steps_median"])]
    rho = (_rho(arrived["w2"], arrived["steps_median"]) if len(arrived) >= RHO_MIN_CELLS
           else math.nan)
    err = per["error"].dropna()
    return {"rho": rho, "rho_cells": int(len(arrived)), "rho_ran": int(t2["ran"].sum()),
            "paper_rho": _rho([r.w2 for r in TABLE_2], [r.steps for r in TABLE_2]),
            "steps_err": float(err.median()) if len(err) else math.nan,
            "steps_err_table2": (float(t2["error"].dropna().median())
                                 if t2["error"].notna().any() else math.nan),
            "per_cell": per.to_dict("records")}


def table_1_mean(cells: pd.DataFrame, x: np.ndarray) -> float:
    """Mean over Table 1's listed cells run of the cell's mean arrivals (paper 4.62)."""
    t1 = {(r.w1, r.w2) for r in TABLE_1}
    rows = [i for i, (a, b) in enumerate(zip(cells["w1"], cells["w2"])) if (a, b) in t1]
    return float(np.mean(np.nanmean(x[rows], axis=1))) if rows else math.nan


def claim_5_runs(df: pd.DataFrame) -> dict[str, int]:
    """Runs at w1 < 0.3 (any cell run) and those with an arrival."""
    low = df[df[W1] < CLAIM_5_W1 - 1e-9]
    return {"runs": int(len(low)), "with_arrival": int((low["arrived"] > 0).sum())}


def score(df: pd.DataFrame, *, alpha: float = ALPHA, n_boot: int = BOOTSTRAP,
          seed: int = 0) -> dict[str, Any]:
    """Everything of the module docstring for the finished runs ``df`` (all its seeds;
    select seeds before). Keys: ``cells``, ``listed``, ``seeds``, ``ll``, ``ll_per_cell``,
    ``ll_interval``, ``ceiling``, ``arrival_cells``, ``steps`` (:func:`steps_statistics`),
    ``table_1_mean``, ``claim_5``, ``itself`` (:func:`ceiling_recall_precision`),
    ``measures`` (:func:`.fit.results_measures`)."""
    from .fit import results_measures

    cells, x, seeds = arrival_matrix(df)
    y = cells["paper"].to_numpy(float)
    ll = float(log_likelihood(x, y, alpha=alpha))
    m = results_measures(df)
    m.pop("rows")
    return {"cells": int(len(cells)), "listed": int(cells["listed"].sum()), "seeds": seeds,
            "runs": int(np.isfinite(x).sum()), "alpha": alpha, "bootstrap": n_boot,
            "ll": ll, "ll_per_cell": ll / len(cells),
            "ll_interval": bootstrap(x, y, n_boot, seed=seed, alpha=alpha)
            if len(seeds) > 1 else (math.nan, math.nan),
            "ceiling": ceiling(x, y, seeds, alpha) if len(seeds) > 1 else None,
            "itself": ceiling_recall_precision(df) if len(seeds) > 1 else None,
            "arrival_cells": arrival_cells(x, seeds), "steps": steps_statistics(df),
            "table_1_mean": table_1_mean(cells, x), "claim_5": claim_5_runs(df),
            "measures": m}


def select_seeds(df: pd.DataFrame, seeds: list[int] | None, path: str = "") -> pd.DataFrame:
    """The runs of ``seeds`` (None: all); a seed the results lack is a UsageError."""
    if seeds is None:
        return df
    absent = sorted(set(seeds) - set(int(s) for s in df["seed"].unique()))
    if absent:
        raise UsageError(f"{path or 'results'}: no run of seed(s) "
                         f"{', '.join(map(str, absent))}")
    return df[df["seed"].isin(seeds)]


def _f(v, fmt="{:.3g}") -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)


def score_text(s: dict[str, Any]) -> str:
    """The terminal block ``reproduce`` prints."""
    m, st, ac = s["measures"], s["steps"], s["arrival_cells"]
    lo, hi = s["ll_interval"]
    lines = [f"score over {s['cells']} known cells ({s['listed']} listed), seeds "
             f"{_seeds(s['seeds'])}, {s['runs']} runs; add-α smoothing α = {s['alpha']:g}:",
             f"  log-likelihood of the paper's table: {s['ll']:.1f} ({s['ll_per_cell']:.4f} "
             f"a cell); {LEVEL:.0%} bootstrap over seeds ({s['bootstrap']} resamples): "
             f"{_f(lo, '{:.1f}')} … {_f(hi, '{:.1f}')}"]
    c = s["ceiling"]
    if c:
        lines.append(f"  ceiling (each seed held out, scored under the others): own draw "
                     f"{c['own_mean']:.1f}, the paper under the same {c['paper_mean']:.1f} "
                     f"(mean over {len(c['seeds'])} held-out seeds)")
        it = s["itself"]
        lines.append(f"  the twin against itself (each seed as the paper, the others' mean "
                     f"as the model): recall {_f(it['recall'], '{:.2f}')}, precision "
                     f"{_f(it['precision'], '{:.2f}')} over {it['cells']} cells")
    lines += [
        f"  arrival cells in one draw: mean {ac['mean']:.1f}, min {ac['min']}, max "
        f"{ac['max']} over seeds (paper {ac['paper']})",
        "  ρ(w2, steps) on Table 2's 23 cells: "
        + (f"{st['rho']:.2f}" if math.isfinite(st["rho"]) else
           f"not reported (arrivals in {st['rho_cells']} of 23 cells, {st['rho_ran']} run; "
           f"needs {RHO_MIN_CELLS})")
        + f" (paper {st['paper_rho']:.2f}); steps error, median over listed cells "
          f"{_f(st['steps_err'], '{:.1%}')} (Table 2's: {_f(st['steps_err_table2'], '{:.1%}')})",
        f"  Table 1 mean arrivals {_f(s['table_1_mean'], '{:.2f}')} (paper 4.62); runs with "
        f"an arrival at w1 < 0.3: {s['claim_5']['with_arrival']} of {s['claim_5']['runs']}",
        f"  mae {_f(m['mae'], '{:.2f}')}, zeros {_f(m['zero_mean'], '{:.3f}')}, recall "
        f"{_f(m['recall'], '{:.2f}')}, precision {_f(m['precision'], '{:.2f}')}"]
    return "\n".join(lines)


def _seeds(seeds: list[int]) -> str:
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}-{seeds[-1]}"
    return ",".join(map(str, seeds))


# --- the twin against itself: recall and precision (was scripts/grid_targets.py) -------


def ceiling_recall_precision(df: pd.DataFrame, arrived_at: float = 0.5) -> dict[str, Any]:
    """Each seed in turn plays the paper (its single run per known cell: "listed" where a
    robot arrived) and the mean of the other seeds the model ("an arrival" at a mean of
    ``arrived_at`` robots, :data:`.fit.ARRIVED`): recall and precision of our own
    simulator against one draw of itself, over the known cells run on every seed."""
    cells, x, seeds = arrival_matrix(df)
    full = np.isfinite(x).all(axis=1)
    x = x[full]
    recall, precision, listed = [], [], []
    for j in range(len(seeds)):
        truth = x[:, j] >= 1
        ours = np.delete(x, j, axis=1).mean(axis=1) >= arrived_at
        listed.append(int(truth.sum()))
        recall.append(float((truth & ours).sum() / truth.sum()) if truth.any() else math.nan)
        precision.append(float((truth & ours).sum() / ours.sum()) if ours.any() else math.nan)
    return {"seeds": seeds, "cells": int(full.sum()), "listed_per_draw": listed,
            "recall": _nanmean(recall), "precision": _nanmean(precision),
            "recall_each": recall, "precision_each": precision}


def _nanmean(v: list[float]) -> float:
    finite = [x for x in v if math.isfinite(x)]
    return float(np.mean(finite)) if finite else math.nan
