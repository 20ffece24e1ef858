"""The paper's seven claims (§5–6) as checks computed from a results table.

Each check takes a results DataFrame (one row per run: the two weight columns
of :mod:`.paper`, ``seed`` and the :func:`swarmphys.output.report.flat_metrics`
columns) and returns a :class:`Outcome`: whether the claim holds, the number
that decides it, and a sentence saying so. :func:`check_claims` runs every
check on all runs together and on each seed alone, so a verdict comes with its
spread over seeds.

The thresholds that turn the paper's words into tests ("strongly", "about
2.5 ×", "weakly") are constants here, documented in ``docs/guide/reproduction.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from .paper import W1, W2

STRONG_RHO = -0.7
"""Claim 1: Spearman ρ(w2, steps) at most this is a "strong" fall."""
FALL_RHO = -0.5
"""Claim 2: Spearman ρ(w2, mean arrivals at that w2) at most this is a fall."""
W2_CUTOFF = 2.7
W2_CUTOFF_TOLERANCE = 0.1
"""Claim 2: "none arrive above w2 ≈ 2.7" is tested on runs with w2 > 2.7 + 0.1."""
RATIO = 2.5
RATIO_TOLERANCE = 0.2
"""Claim 3: "about 2.5 ×" accepts w1 ≥ (1 − 0.2) · 2.5 · w2 = 2 · w2."""
RATIO_VIOLATIONS = 0.05
"""Claim 3: at most this fraction of the runs with an arrival may lie below the ratio."""
PLATEAU = 0.75
"""Claim 4: a curve "stays" at its maximum when its value at the largest w1 is
at least this fraction of the maximum."""
W1_MIN = 0.3
"""Claim 5: no arrival for w1 below this."""
WEAK_CV = 0.25
"""Claim 6: steps depend weakly on w1 at a w2 when their coefficient of
variation over w1 is at most this."""
SMALL_W2 = 0.3
LARGE_W2 = 1.0
"""Claim 6: "small" w2 is ≤ 0.3; the "weak" dependence is tested at w2 ≥ 1."""
GROW_RHO = 0.2
"""Claim 7: robot–robot collision episodes grow with a weight when their
Spearman ρ with it is at least this."""
FIGURE_8_W2 = (0.1, 0.2, 1.0, 1.5)

CLAIMS = {
    1: "The number of steps to reach the goal falls strongly as w2 grows.",
    2: "Arrivals fall as w2 grows, and none arrive above w2 ≈ 2.7.",
    3: "At least one robot arrives only when w1 ≥ about 2.5 × w2.",
    4: "Arrivals rise with w1 to a maximum and stay there.",
    5: "No robot arrives for w1 < 0.3.",
    6: "Steps depend weakly on w1, except at small w2.",
    7: "Collisions between robots grow as both weights grow.",
}
"""The claims of the paper's §5–6, in its order."""


@dataclass(frozen=True)
class Outcome:
    """One check on one set of runs. ``holds`` is None when the data cannot decide."""

    holds: bool | None
    value: float
    """The number that decides the claim (see each check)."""
    detail: str


@dataclass(frozen=True)
class Verdict:
    """A claim checked on all runs, and on each seed alone."""

    number: int
    claim: str
    overall: Outcome
    seeds: list[int] = field(default_factory=list)
    per_seed: list[Outcome] = field(default_factory=list)

    @property
    def seeds_holding(self) -> int:
        return sum(o.holds is True for o in self.per_seed)

    @property
    def spread(self) -> tuple[float, float]:
        """Mean and standard deviation of the deciding number over seeds."""
        v = np.array([o.value for o in self.per_seed if math.isfinite(o.value)])
        if len(v) == 0:
            return math.nan, math.nan
        return float(v.mean()), float(v.std(ddof=1)) if len(v) > 1 else 0.0

    @property
    def label(self) -> str:
        return verdict_label(self.overall.holds)


def verdict_label(holds: bool | None) -> str:
    return {True: "holds", False: "does not hold", None: "not testable"}[holds]


# --- helpers -------------------------------------------------------------------


def _cells(df: pd.DataFrame, column: str) -> pd.DataFrame:
    """Mean of ``column`` per (w1, w2) cell over seeds, NaN-skipping."""
    return df.groupby([W1, W2], as_index=False)[column].mean()


def _rho(x, y) -> float:
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return math.nan
    return float(spearmanr(x[ok], y[ok]).statistic)


def _steps(df: pd.DataFrame) -> pd.Series:
    return pd.to_numeric(df["last_arrival_step"], errors="coerce")


# --- the checks ------------------------------------------------------------------


def claim_1(df: pd.DataFrame) -> Outcome:
    """Spearman ρ between w2 and the cell-mean step of the last arrival (runs with arrivals)."""
    d = df.assign(_s=_steps(df)).dropna(subset=["_s"])
    cells = _cells(d, "_s")
    rho = _rho(cells[W2], cells["_s"])
    if math.isnan(rho):
        return Outcome(None, rho, "too few runs with arrivals at distinct w2")
    by_w2 = cells.groupby(W2)["_s"].median()
    ratio = by_w2.iloc[0] / by_w2.iloc[-1]
    return Outcome(rho <= STRONG_RHO, rho,
                   f"Spearman ρ(w2, steps) = {rho:.2f} (threshold ≤ {STRONG_RHO}); median "
                   f"steps {by_w2.iloc[0]:.0f} at w2 = {by_w2.index[0]:g} vs "
                   f"{by_w2.iloc[-1]:.0f} at w2 = {by_w2.index[-1]:g} ({ratio:.1f}×)")


def claim_2(df: pd.DataFrame) -> Outcome:
    """ρ(w2, mean arrivals at w2) ≤ FALL_RHO, and no arrival above the cutoff.
    The deciding number is the largest w2 at which any robot arrived."""
    by_w2 = df.groupby(W2)["arrived"].mean()
    rho = _rho(by_w2.index, by_w2.values)
    above = df[df[W2] > W2_CUTOFF + W2_CUTOFF_TOLERANCE]
    arrived = df[df["arrived"] > 0]
    top = float(arrived[W2].max()) if len(arrived) else math.nan
    if math.isnan(rho) or above.empty:
        return Outcome(None, top, "needs several w2 values including some above "
                                  f"{W2_CUTOFF + W2_CUTOFF_TOLERANCE:g}")
    none_above = int(above["arrived"].sum()) == 0
    falls = rho <= FALL_RHO
    return Outcome(falls and none_above, top,
                   f"ρ(w2, mean arrivals) = {rho:.2f} (threshold ≤ {FALL_RHO}); "
                   f"{int((above['arrived'] > 0).sum())} of {len(above)} runs with "
                   f"w2 > {W2_CUTOFF + W2_CUTOFF_TOLERANCE:g} had arrivals; "
                   f"largest w2 with an arrival: {top:g}")


def claim_3(df: pd.DataFrame) -> Outcome:
    """Fraction of the runs with an arrival that have w1 < 0.8 · 2.5 · w2."""
    arrived = df[df["arrived"] > 0]
    if arrived.empty:
        return Outcome(None, math.nan, "no run had an arrival")
    ratio = arrived[W1] / arrived[W2]
    limit = (1 - RATIO_TOLERANCE) * RATIO
    bad = float(np.mean(ratio < limit))
    return Outcome(bad <= RATIO_VIOLATIONS, bad,
                   f"{bad:.0%} of {len(arrived)} runs with an arrival have w1/w2 < {limit:g} "
                   f"(allowed ≤ {RATIO_VIOLATIONS:.0%}); smallest w1/w2 with an arrival: "
                   f"{ratio.min():.2g}")


def claim_4(df: pd.DataFrame) -> Outcome:
    """For each Figure 8 series (w2 = 0.1, 0.2, 1, 1.5 where present): mean
    arrivals vs w1 rise above their value at the smallest w1 and end at
    ≥ PLATEAU × their maximum. The number is the fraction of series that do."""
    cells = _cells(df, "arrived")
    results = []
    for w2 in FIGURE_8_W2:
        s = cells[np.isclose(cells[W2], w2)].sort_values(W1)["arrived"].to_numpy()
        if len(s) < 3:
            continue
        peak = s.max()
        results.append(bool(peak > s[0] and peak > 0 and s[-1] >= PLATEAU * peak))
    if not results:
        return Outcome(None, math.nan, "no Figure 8 series with 3 or more w1 values")
    frac = float(np.mean(results))
    return Outcome(frac > 0.5, frac,
                   f"{sum(results)} of {len(results)} curves (w2 = "
                   f"{', '.join(f'{w:g}' for w in FIGURE_8_W2)}) rise to a maximum and end at "
                   f"≥ {PLATEAU:.0%} of it")


def claim_5(df: pd.DataFrame) -> Outcome:
    """Robots arrived in runs with w1 < 0.3 (the number: their mean per run)."""
    low = df[df[W1] < W1_MIN - 1e-9]
    if low.empty:
        return Outcome(None, math.nan, f"no run with w1 < {W1_MIN:g}")
    n = int((low["arrived"] > 0).sum())
    mean = float(low["arrived"].mean())
    return Outcome(n == 0, mean,
                   f"{n} of {len(low)} runs with w1 < {W1_MIN:g} had arrivals "
                   f"(mean {mean:.2f} robots per run)")


def claim_6(df: pd.DataFrame) -> Outcome:
    """Coefficient of variation over w1 of the cell-mean steps, per w2: median at
    w2 ≥ 1 must be ≤ WEAK_CV and below the median at w2 ≤ 0.3."""
    d = df.assign(_s=_steps(df)).dropna(subset=["_s"])
    cells = _cells(d, "_s")
    cv = cells.groupby(W2)["_s"].agg(lambda s: s.std(ddof=0) / s.mean() if len(s) >= 3
                                     else math.nan).dropna()
    large = cv[cv.index >= LARGE_W2]
    small = cv[cv.index <= SMALL_W2]
    if large.empty:
        return Outcome(None, math.nan, f"no w2 ≥ {LARGE_W2:g} with arrivals at 3+ w1 values")
    lg = float(large.median())
    sm = float(small.median()) if len(small) else math.nan
    weak = lg <= WEAK_CV
    except_small = math.isnan(sm) or sm > lg
    return Outcome(weak and except_small, lg,
                   f"median coefficient of variation of steps over w1: {lg:.2f} at w2 ≥ "
                   f"{LARGE_W2:g} (threshold ≤ {WEAK_CV}), "
                   f"{'n/a' if math.isnan(sm) else f'{sm:.2f}'} at w2 ≤ {SMALL_W2:g}")


def claim_7(df: pd.DataFrame) -> Outcome:
    """Spearman ρ of robot–robot collision episodes with w1 and with w2 (per run);
    the number is the smaller of the two."""
    rr = df["robot_robot_episodes"]
    r1, r2 = _rho(df[W1], rr), _rho(df[W2], rr)
    if math.isnan(r1) or math.isnan(r2):
        return Outcome(None, math.nan, "robot–robot collisions do not vary, or too few runs")
    lo = min(r1, r2)
    return Outcome(lo >= GROW_RHO, lo,
                   f"Spearman ρ(w1, robot–robot episodes) = {r1:.2f}, ρ(w2, …) = {r2:.2f} "
                   f"(both must be ≥ {GROW_RHO}); mean {rr.mean():.2f} episodes per run")


CHECKS: dict[int, Callable[[pd.DataFrame], Outcome]] = {
    1: claim_1, 2: claim_2, 3: claim_3, 4: claim_4, 5: claim_5, 6: claim_6, 7: claim_7}


def check_claims(df: pd.DataFrame) -> list[Verdict]:
    """Every claim on the finished runs, all together and each seed's alone (the spread)."""
    from ..results import ok_rows

    df = ok_rows(df)
    seeds = sorted(df["seed"].unique()) if "seed" in df else []
    out = []
    for n, check in CHECKS.items():
        per = [check(df[df["seed"] == s]) for s in seeds] if len(seeds) > 1 else []
        out.append(Verdict(n, CLAIMS[n], check(df), [int(s) for s in seeds] if per else [],
                           per))
    return out


def verdicts_markdown(verdicts: list[Verdict]) -> str:
    """A Markdown table: claim, verdict on all runs, seeds on which it holds, evidence."""
    lines = ["| # | Claim | Verdict (all seeds) | Holds on seeds | Deciding number: mean ± sd "
             "over seeds | Evidence (all seeds) |", "|---|---|---|---|---|---|"]
    for v in verdicts:
        if v.per_seed:
            m, s = v.spread
            seeds = f"{v.seeds_holding}/{len(v.per_seed)}"
            spread = "n/a" if math.isnan(m) else f"{m:.3g} ± {s:.2g}"
        else:
            seeds, spread = "-", "-"
        lines.append(f"| {v.number} | {v.claim} | **{v.label}** | {seeds} | {spread} | "
                     f"{v.overall.detail} |")
    return "\n".join(lines) + "\n"


def verdicts_text(verdicts: list[Verdict]) -> str:
    """Plain text for the terminal: one block per claim."""
    out = []
    for v in verdicts:
        n = len(v.per_seed)
        pooled = f" over the {n} seeds together" if n > 1 else ""
        seeds = (f"; seed by seed it holds on {v.seeds_holding} of {n}" if n > 1 else "")
        out.append(f"claim {v.number}: {v.label.upper()}{pooled}{seeds}\n  {v.claim}\n  "
                   f"{v.overall.detail}")
    return "\n".join(out)
