"""Issue 21's parameter uncertainty of a band-aware fit: a bootstrap of its best values
over seeds. ``scripts/band_fit.py bootstrap`` writes the loss table; the guide's table
("Parameter uncertainty: a bootstrap of the best values") is :func:`table_markdown` of
it, which a test regenerates and compares.

Design. The :data:`TOP` best complete trials of a study are run again on the fit's own
cells (:func:`.band_fits.fit_cells`, its region weights) at :data:`SEEDS`, fit-side seeds
that neither the study (101–103) nor the evaluation (201–205) used, and each trial's loss
is kept per seed: the study's loss (:data:`.fit.SUMMED_WEIGHTS`) on that one seed's runs.
A resample draws :data:`SEEDS`' count of seeds with replacement and scores each trial
by the mean of its losses at the drawn seeds; its best values are those of the trial
with the least score. Over :data:`RESAMPLES` resamples this gives each value's spread
and how often each trial is best.

Why seeds, and why per seed: the seeds are what the fit's choice of a trial depends on
(the issue's "the fit is specific to its seeds"); every cell of a run shares them, so
cells are not resampled. The loss is taken per seed so a resample is a mean of numbers
already computed; a one-seed loss smooths each cell's distribution of arrivals over one
draw (add-α), so its level is not the three-seed fit loss's, only its ranking is used.
The bootstrap picks among the trials run, not among all values: the spread it gives is
of the best among :data:`TOP` candidates, a lower bound on the values' uncertainty.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

TOP = 10
"""Trials re-run per study: the best complete ones by their fit loss."""
SEEDS = (301, 302, 303, 304, 305)
"""Fresh fit-side seeds: not the fits' 101–103, the evaluation's 201–205, the first fits'
1–8, the probe's 11–13. Five, as many as the shared machine's CPU allowed (each is
2 × 10 trials × 942 runs, about 70 s of CPU)."""
RESAMPLES = 2000
RNG_SEED = 0


def loss_matrix(table: pd.DataFrame) -> tuple[list[int], list[int], np.ndarray]:
    """(trial numbers, seeds, losses[trial, seed]) of a long table with columns
    ``number``, ``seed``, ``loss``; trials in the order of their fit rank (``rank``)
    when given, else of their numbers. Each (trial, seed) must be there once."""
    order = "rank" if "rank" in table else "number"
    trials = list(table.sort_values(order).drop_duplicates("number")["number"])
    seeds = sorted(table["seed"].unique())
    if table.duplicated(["number", "seed"]).any():
        raise ValueError("a (trial, seed) appears twice in the loss table")
    m = table.pivot(index="number", columns="seed", values="loss").reindex(
        index=trials, columns=seeds)
    if m.isna().any().any():
        raise ValueError("the loss table misses a (trial, seed)")
    return [int(t) for t in trials], [int(s) for s in seeds], m.to_numpy(float)


def draws(n_seeds: int, resamples: int = RESAMPLES, rng_seed: int = RNG_SEED) -> np.ndarray:
    """Seed indices of each resample (``resamples`` × ``n_seeds``, with replacement)."""
    return np.random.default_rng(rng_seed).integers(0, n_seeds, size=(resamples, n_seeds))


def best_per_resample(losses: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Per resample (a row of seed indices ``idx``), the index of the trial whose mean
    loss over those seeds is least; a tie goes to the better-ranked trial (the first)."""
    return np.argmin(losses[:, idx].mean(axis=2), axis=0)


def summary(table: pd.DataFrame, values: pd.DataFrame, params,
            resamples: int = RESAMPLES, rng_seed: int = RNG_SEED) -> dict:
    """The bootstrap of one study: ``table`` the long loss table, ``values`` one row per
    trial (``number`` and each of ``params``). Returns the share of resamples each trial
    is best, the fit's best trial's share (``stays_best``: the first in rank), and per
    value the fit's best, the median and 2.5–97.5 % of the resampled best."""
    trials, seeds, losses = loss_matrix(table)
    pick = best_per_resample(losses, draws(len(seeds), resamples, rng_seed))
    share = np.bincount(pick, minlength=len(trials)) / len(pick)
    v = values.set_index("number").loc[trials]
    out = {"trials": trials, "seeds": seeds, "resamples": resamples, "share": share.tolist(),
           "stays_best": float(share[0]), "mean_loss": losses.mean(axis=1).tolist(),
           "best_on_all": trials[int(np.argmin(losses.mean(axis=1)))], "values": {}}
    for p in params:
        x = v[p].to_numpy(float)[pick]
        out["values"][p] = {"fit_best": float(v[p].iloc[0]), "median": float(np.median(x)),
                            "lo": float(np.quantile(x, 0.025)),
                            "hi": float(np.quantile(x, 0.975)),
                            "top_lo": float(v[p].min()), "top_hi": float(v[p].max())}
    return out


def _g(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


def table_markdown(studies: dict[str, dict], params, ranges: dict) -> str:
    """Per value (rows) and study (label → :func:`summary`; columns): the fit's best, the
    bootstrap's median and 95 % range, and the range over the trials re-run; then how
    often the fit's best trial stays best and which trial is best on all seeds."""
    cols = list(studies)
    lines = ["| value | range | " + " | ".join(
        f"{k}: fit's best; bootstrap median (95 %); top {len(s['trials'])} trials"
        for k, s in studies.items()) + " |", "|---|---|" + "---|" * len(cols)]
    for p in params:
        cells = []
        for s in studies.values():
            d = s["values"][p]
            cells.append(f"{_g(d['fit_best'])}; {_g(d['median'])} ({_g(d['lo'])} … "
                         f"{_g(d['hi'])}); {_g(d['top_lo'])} … {_g(d['top_hi'])}")
        lo, hi = ranges[p]
        lines.append(f"| `{p}` | {_g(lo)} … {_g(hi)} | " + " | ".join(cells) + " |")
    lines.append("| the fit's best trial stays best | – | " + " | ".join(
        f"{s['stays_best']:.0%} of {s['resamples']} resamples (trial {s['trials'][0]})"
        for s in studies.values()) + " |")
    lines.append("| trials ever best (share of resamples) | – | " + " | ".join(
        ", ".join(f"{t}: {x:.1%}" for t, x in sorted(zip(s["trials"], s["share"]),
                                                    key=lambda tx: -tx[1]) if x > 0)
        for s in studies.values()) + " |")
    lines.append(f"| best on all {len(next(iter(studies.values()))['seeds'])} seeds "
                 "(mean loss, nats) | – | " + " | ".join(
                     f"trial {s['best_on_all']} ({min(s['mean_loss']):.1f}; the fit's "
                     f"best {s['mean_loss'][0]:.1f})" for s in studies.values()) + " |")
    return "\n".join(lines) + "\n"


FILE = "bootstrap.csv"
"""The loss table in a study's asset folder: one row per (trial, seed)."""


def study_summary(folder, params, resamples: int = RESAMPLES) -> dict | None:
    """:func:`summary` of a study's ``bootstrap.csv`` against its ``trials.csv``, or None
    when the study has no loss table."""
    from pathlib import Path

    folder = Path(folder)
    if not (folder / FILE).is_file():
        return None
    table = pd.read_csv(folder / FILE)
    values = pd.read_csv(folder / "trials.csv")
    return summary(table, values[values["number"].isin(table["number"])], params, resamples)


def assets_markdown(assets) -> str | None:
    """The guide's table from ``docs/assets/reproduction/band_fit/``: every summed-loss
    study with a loss table, kinematic then rigid (None if none)."""
    from . import band_fits as bf
    from . import calibrate as cal

    studies = {bf.label(r, "summed"): s for r in [*bf.READINGS, *bf.RIGID_FITS]
               if (s := study_summary(bf.folder(assets, r, "summed"), bf.PARAMS)) is not None}
    ranges = {p: (cal.PARAMS[p].low, cal.PARAMS[p].high) for p in bf.PARAMS}
    return table_markdown(studies, bf.PARAMS, ranges) if studies else None
