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
an argument). ``steps_err`` is 1 when no listed cell has an arrival. The other losses
(:data:`LOSSES`) weigh the scoring rule's terms: :data:`SCORE_WEIGHTS` per cell,
:data:`SUMMED_WEIGHTS` summed, in nats.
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
"""Weight of each measure in :func:`loss` (``calibrate --loss counts``, the first fits)."""
SCORE_WEIGHTS = {"nll": 1.0, "steps_err": 1.0, "rho_term": 1.0, "claims_missed_seeds": 1.0}
"""``calibrate --loss score`` (the default): the scoring rule's negative log-likelihood
per cell (:mod:`.scoring`, add-α), the steps' relative error, how far ρ(w2, steps) on
Table 2 is above the paper's −0.97, and the share of per-seed claim verdicts missed."""
SUMMED_WEIGHTS = {"nll_sum": 1.0, "steps_nll": 1.0, "rho_nll": 1.0, "claims_nll": 1.0}
"""``calibrate --loss summed`` (issue 21's band-aware fits): every term in nats, so none is
cheap against another. The scoring rule's log-likelihood *summed* over the cells, each
cell standing for its stratum's share of the known region (``weights`` of
:func:`measures`, :func:`region_weights`); the per-cell steps as a log-normal likelihood
with :data:`STEPS_SIGMA`; ρ(w2, steps) on Table 2 as the likelihood of the paper's ρ under
Fisher's z (:func:`rho_nll`); each per-seed claim verdict missed at the cost of a listed
cell the model never matches (:func:`claim_cost`)."""
LOSSES = {"score": SCORE_WEIGHTS, "counts": WEIGHTS, "summed": SUMMED_WEIGHTS}
"""``calibrate --loss NAME`` → the weights of :func:`loss`."""
TERMS = tuple(dict.fromkeys([*WEIGHTS, *SCORE_WEIGHTS, *SUMMED_WEIGHTS]))
"""Every measure a loss may weigh (``calibrate --weights TERM=W``)."""
BAND = (6.0, 10.0, 2.0, 3.5)
"""w1 ≥ 6, w2 = 2 … 3.5: where the twins' arrivals fill a band the paper keeps sparse."""
ARRIVED = 0.5
"""A cell "has an arrival" when its mean over seeds reaches this many robots."""
STEPS_SIGMA = 0.10
"""The relative scatter of a cell's steps the ``steps_nll`` term allows: the paper's steps
are one draw, the model's a median over seeds, and 10 % is the issue's target for the
median steps error. Cost (log ratio)² / 2σ²: a cell 10 % long costs 0.45 nats (10 %
short 0.56), 30 % long 3.4, 50 % long 8.2."""
STEPS_CAP = math.log(1.5) ** 2 / (2 * STEPS_SIGMA ** 2)
"""The most one listed cell's steps can cost, 8.22 nats (a cell 50 % long), and what a
listed cell where the model never arrives costs: the paper saw a step count there, and no
arrival is no nearer to it than a count 50 % off. Without it a model that arrives nowhere
would pay nothing in steps (a first fit on the summed loss found that model: every zero
right, every listed cell missed, and a lower loss than the start scenario's)."""
SPEARMAN_VAR = 1.06
"""Var(atanh ρ_s) ≈ 1.06 / (n − 3) for Spearman's ρ over n pairs (Fieller, Hartley and
Pearson 1957)."""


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


def in_block(c, block: tuple[float, float, float, float]) -> bool:
    """The cell lies in ``(w1_lo, w1_hi, w2_lo, w2_hi)``, ends included."""
    a, b, lo, hi = block
    return a - 1e-9 <= c.w1 <= b + 1e-9 and lo - 1e-9 <= c.w2 <= hi + 1e-9


def band_sample(n: int = 1000, band: int = 300, seed: int = 0) -> list[KnownCell]:
    """A stratified sample of ``n`` known cells: the 39 listed, ``band`` zeros of the
    band :data:`BAND`, the 8 zeros next to Table 1, and the rest drawn from the other
    zeros in proportion to the two tables' regions (a fixed generator)."""
    zeros = zero_cells()
    near = [c for c in zeros if c.w1 <= 1.0 and c.w2 <= 0.3 and c.w1 >= 0.3]
    in_band = [c for c in zeros if in_block(c, BAND)]
    if not 0 <= band <= len(in_band):
        raise UsageError(f"band sample: {band} band cells asked, the band has {len(in_band)} "
                         "known zeros")
    fixed = len(listed_cells()) + len(near) + band
    if n < fixed:
        raise UsageError(f"band sample: {n} cells cannot hold the 39 listed, the 8 next to "
                         f"Table 1 and {band} band cells")
    rng = np.random.default_rng(seed)
    pick_band = [in_band[i] for i in sorted(rng.choice(len(in_band), band, replace=False))]
    taken = set(near) | set(in_band)
    rest = [c for c in zeros if c not in taken]
    strata = [[c for c in rest if c.source.endswith("table 1 region")],
              [c for c in rest if c.source.endswith("table 2 region")]]
    left = n - fixed
    sizes = [round(left * len(s) / len(rest)) for s in strata]
    sizes[1] = left - sizes[0]
    out = listed_cells() + near + pick_band
    for stratum, k in zip(strata, sizes):
        out += [stratum[i] for i in sorted(rng.choice(len(stratum), k, replace=False))]
    return out


def parse_block(text: str) -> tuple[float, float, float, float]:
    """``calibrate --hold-out W1LO:W1HI,W2LO:W2HI`` (e.g. ``9:10,2:2.6``)."""
    try:
        w1, w2 = text.split(",")
        a, b = (float(v) for v in w1.split(":"))
        lo, hi = (float(v) for v in w2.split(":"))
    except ValueError:
        raise UsageError(f"--hold-out {text}: expected W1LO:W1HI,W2LO:W2HI, e.g. "
                         "9:10,2:2.6") from None
    if a > b or lo > hi:
        raise UsageError(f"--hold-out {text}: a range runs down; expected LO ≤ HI")
    return a, b, lo, hi


def hold_out(cells: Sequence[KnownCell], blocks: Sequence[tuple[float, float, float, float]]
             ) -> tuple[list[KnownCell], list[KnownCell]]:
    """(cells to fit, cells held out): a cell in any of ``blocks`` is held out of the fit
    and reported on beside it (on the report seeds)."""
    held = [c for c in cells if any(in_block(c, b) for b in blocks)]
    return [c for c in cells if c not in held], held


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
    for ``data`` with ``overrides`` and the cell's weights, in the cells' order. The runs
    inside the compiled run's model go many to a compiled call
    (:func:`~swarmphys.experiments.sweep.worker.run_chunk`): the same numbers. ``jobs``
    > 1: that many worker processes, each with the cores left as numba threads
    (:func:`~swarmphys.experiments.sweep.executors.threads_for`), which import the
    modules that registered the scenario's behaviors first, as a sweep's workers do. The
    first cell whose run fails raises its error."""
    from ..sweep.worker import run_chunk

    args = tuple((i, (*overrides, f"{W1}={c.w1}", f"{W2}={c.w2}"), seed)
                 for i, c in enumerate(cells))
    if jobs <= 1 or len(args) <= 1:
        return run_chunk(args, data)
    from ..sweep.executors import plugin_modules, worker_pool

    size = -(-len(args) // (4 * jobs))
    chunks = [args[k:k + size] for k in range(0, len(args), size)]
    imports = plugin_modules(_behavior_names(data))
    with worker_pool(min(jobs, len(chunks))) as pool:
        return [m for part in pool.map(run_chunk, chunks, [data] * len(chunks),
                                       [imports] * len(chunks)) for m in part]


def _behavior_names(data: dict) -> set[str]:
    """The behaviors a scenario's data names, its groups' included."""
    names = set(data.get("behaviors") or {})
    robots = data.get("robots")
    for group in robots if isinstance(robots, list) else ():
        if isinstance(group, dict):
            names.update(group.get("behaviors") or {})
    return names


def evaluate(data: dict, overrides: Sequence[str], cells: Sequence[KnownCell],
             seeds: Iterable[int], *, jobs: int = 1,
             after_seed: Callable[[int, dict], None] | None = None,
             weights: Sequence[float] | None = None) -> dict[str, Any]:
    """Run every cell at every seed and return :func:`measures` (with ``rows``; ``weights``
    the cells' weights in ``nll_sum``). ``after_seed(i, measures)`` is called after each
    seed with the measures so far (pruning, progress); it may raise to stop."""
    runs: list[list[dict]] = [[] for _ in cells]
    seeds = list(seeds)
    for i, seed in enumerate(seeds):
        for cell_runs, m in zip(runs, run_cells(data, overrides, cells, seed, jobs)):
            cell_runs.append({**m, "seed": seed})
        if after_seed is not None:
            after_seed(i, measures(cells, runs, weights))
    return measures(cells, runs, weights)


def measures(cells: Sequence[KnownCell], runs: Sequence[Sequence[dict]],
             weights: Sequence[float] | None = None) -> dict[str, Any]:
    """The measures of the module docstring from each cell's runs (metrics dicts), and
    the terms of :data:`SUMMED_WEIGHTS`: ``nll_sum`` weighs cell i's nll by ``weights[i]``
    (the known cells it stands for, :func:`region_weights`; default 1 each)."""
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
        "nll": _nll(rows),
        "nll_sum": float(np.dot(_cell_nll(rows), np.ones(len(rows)) if weights is None
                                else np.asarray(weights, float))) if rows else math.nan,
        "steps_nll": float(sum(STEPS_CAP if r["steps"] is None else min(
            STEPS_CAP, math.log(r["steps"] / r["paper_steps"]) ** 2 / (2 * STEPS_SIGMA ** 2))
            for r in listed)),
    }
    out.update(_rho_term(rows))
    out["rho_nll"] = rho_nll(out["rho"], out["rho_cells"], out["rho_term"])
    out.update(_claims(cells, runs))
    out["claims_nll"] = out["claims_missed_count"] * claim_cost(out["seeds"])
    out["rows"] = rows
    return out


def claim_cost(seeds: int) -> float:
    """Nats a missed per-seed claim verdict costs: a listed cell whose count the model
    never gives in ``seeds`` seeds, −log(α / (S + 10 α)) (3.69 at S = 3): a claim is a
    sentence of the paper's as sure as one of its table's rows."""
    from .scoring import ALPHA, COUNTS

    return -math.log(ALPHA / (seeds + COUNTS * ALPHA)) if seeds else 0.0


def rho_nll(rho: float, n: int, term: float = 0.0) -> float:
    """−log-likelihood (up to a constant) of the paper's ρ(w2, steps) = −0.97 on Table 2
    when the model's is ``rho`` over ``n`` cells: Fisher's z, atanh ρ normal with variance
    :data:`SPEARMAN_VAR` / (n − 3). ρ = −0.8 over 20 cells costs 7.9 nats, ρ = 0 costs
    35.1, ρ = −0.99 2.5. When Table 2 was evaluated but fewer than 18 of its cells arrive
    (``term`` 1, no ρ) the cost is that of ρ = 0 over 18 cells: no trend seen; when Table 2 was not
    evaluated (``term`` NaN) it is 0."""
    from .scoring import PAPER_RHO, RHO_MIN_CELLS

    if math.isnan(rho):
        if math.isnan(term):
            return 0.0
        rho, n = 0.0, RHO_MIN_CELLS
    z = math.atanh(max(-0.999, min(0.999, rho))) - math.atanh(PAPER_RHO)
    return z * z * (n - 3) / (2 * SPEARMAN_VAR)


def stratum(c: KnownCell) -> str:
    """The stratum of :func:`band_sample` a known cell belongs to."""
    if c.steps is not None:
        return "listed"
    if 0.3 <= c.w1 <= 1.0 and c.w2 <= 0.3:
        return "near table 1"
    if in_block(c, BAND):
        return "band"
    return "table 1 region" if c.source.endswith("table 1 region") else "table 2 region"


def loss_cell_weights(cells: Sequence[KnownCell], weights: dict[str, float],
                      blocks: Sequence[tuple[float, float, float, float]] = ()
                      ) -> list[float] | None:
    """The cells' weights in ``nll_sum`` for a loss that weighs it: :func:`region_weights`
    when every cell is one of the paper's known cells (each stratum its share of the
    region less the held-out ``blocks``), else None (1 each: cells of ``--data``, whose
    region is not known). ``calibrate --hold-out`` and ``scripts/band_fit.py`` both weigh
    their cells here, so a fit's loss is the same whichever ran it."""
    from .paper import known_cells

    if not weights.get("nll_sum"):
        return None
    known = known_cells()
    if not all(known.get((c.w1, c.w2)) == c for c in cells):
        return None
    return region_weights(cells, blocks)


def region_weights(cells: Sequence[KnownCell],
                   blocks: Sequence[tuple[float, float, float, float]] = ()) -> list[float]:
    """Per cell of a sample of known cells, the known cells (less those in ``blocks``) of
    its stratum over the sample's cells of that stratum: a stratum's cells then weigh its
    true share of the region, and Σ weight × nll estimates the summed nll over the whole
    known region (less the blocks). The listed cells weigh 1; in the band fits each band
    zero of the sample stands for 2.1 of the band's zeros, each other Table 2 zero for 11.7."""
    from .paper import known_cells

    total: dict[str, int] = {}
    for c in known_cells().values():
        if not any(in_block(c, b) for b in blocks):
            total[stratum(c)] = total.get(stratum(c), 0) + 1
    taken: dict[str, int] = {}
    for c in cells:
        taken[stratum(c)] = taken.get(stratum(c), 0) + 1
    return [total.get(stratum(c), 0) / taken[stratum(c)] for c in cells]


def _claims(cells: Sequence[KnownCell], runs: Sequence[Sequence[dict]]) -> dict[str, Any]:
    import pandas as pd

    from .claims import check_claims

    df = pd.DataFrame([{W1: c.w1, W2: c.w2, "seed": m["seed"], "arrived": m["arrived"],
                        "last_arrival_step": m["last_arrival_step"],
                        "robot_robot_episodes": m["robot_robot_episodes"]}
                       for c, rs in zip(cells, runs) for m in rs])
    verdicts = check_claims(df)
    decided = [v.overall.holds for v in verdicts if v.overall.holds is not None]
    per_seed = [o.holds for v in verdicts for o in (v.per_seed or [v.overall])
                if o.holds is not None]
    return {"claims_decided": len(decided), "claims_holding": sum(decided),
            "claims_missed_count": len(per_seed) - sum(per_seed),
            "claims_missed": (1 - sum(decided) / len(decided)) if decided else 0.0,
            "claims_missed_seeds": (1 - sum(per_seed) / len(per_seed)) if per_seed else 0.0}


def _cell_nll(rows: list[dict]) -> np.ndarray:
    """Per cell −log p_c(paper_c), p_c the add-α distribution of the cell's arrivals over
    its seeds (:func:`.scoring.log_likelihood`; a fractional data value is rounded to a
    count)."""
    from .scoring import ALPHA, COUNTS

    return -np.log([(sum(a == round(r["paper"]) for a in r["arrived"]) + ALPHA)
                    / (len(r["arrived"]) + COUNTS * ALPHA) for r in rows])


def _nll(rows: list[dict]) -> float:
    """Mean over the cells of :func:`_cell_nll`."""
    return float(np.mean(_cell_nll(rows))) if rows else math.nan


def _rho_term(rows: list[dict]) -> dict[str, float]:
    """ρ(w2, median steps) over the Table 2 rows among the cells, and its loss term
    max(0, ρ − ρ_paper) / 2 (0 at the paper's −0.97 or below, ≈ 1 at ρ = 1): NaN when
    fewer than 18 of Table 2's cells are evaluated (the term then counts 0), 1 when
    they are but fewer than 18 arrive (ρ is not reported)."""
    from .paper import TABLE_2
    from .scoring import PAPER_RHO, RHO_MIN_CELLS, _rho

    t2 = {(r.w1, r.w2) for r in TABLE_2}
    mine = [r for r in rows if (r["w1"], r["w2"]) in t2 and r["listed"]]
    arrived = [r for r in mine if r["steps"] is not None]
    if len(mine) < RHO_MIN_CELLS:
        return {"rho": math.nan, "rho_term": math.nan, "rho_cells": len(arrived)}
    if len(arrived) < RHO_MIN_CELLS:
        return {"rho": math.nan, "rho_term": 1.0, "rho_cells": len(arrived)}
    rho = _rho([r["w2"] for r in arrived], [r["steps"] for r in arrived])
    return {"rho": rho, "rho_term": 1.0 if math.isnan(rho) else max(0.0, rho - PAPER_RHO) / 2,
            "rho_cells": len(arrived)}


def results_measures(df) -> dict[str, Any]:
    """:func:`measures` of a results table (``reproduce``'s ``results.csv``, any
    grid): over the grid cells whose paper value is known (:func:`.paper.paper_cell`),
    each with all its seeds' runs; cells the paper does not know are left out."""
    from .paper import paper_cell

    cells, runs = [], []
    keep = ("arrived", "last_arrival_step", "robot_robot_episodes", "seed")
    by_cell: dict[tuple, list] = {}   # groupby's groups, in one pass over the rows
    for row in df[[W1, W2, *keep]].itertuples(index=False):
        by_cell.setdefault((row[0], row[1]), []).append(row[2:])
    for w1, w2 in sorted(by_cell):
        c = paper_cell(float(w1), float(w2))
        if c is None:
            continue
        cells.append(c)
        runs.append([{k: (None if k == "last_arrival_step" and _missing(v) else v)
                      for k, v in zip(keep, row)} for row in by_cell[w1, w2]])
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
