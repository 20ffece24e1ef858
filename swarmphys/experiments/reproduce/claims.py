"""The paper's seven claims (§5–6) as checks computed from a results table.

Each check takes a results DataFrame (one row per run: the two weight columns
of :mod:`.paper`, ``seed`` and the :func:`swarmphys.output.report.flat_metrics`
columns) and returns a :class:`Outcome`: whether the claim holds, the number
that decides it, and a sentence saying so. :func:`check_claims` runs every
check on all runs together and on each seed alone, so a verdict comes with its
spread over seeds: per-seed verdicts come first (the paper's tables are one
run per cell, so a claim is a statement about one draw), the pooled verdict beside
them. Each check quotes the paper's sentence it tests (:data:`PAPER`).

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
RATIO_MARGIN = 0.1
"""Claim 3: no arrival in any run with w1 < 2.5 · w2 − 0.1 (one grid step of w1 below
the line; the paper's own smallest ratio with an arrival is 2.67), with no share of
exceptions."""
PLATEAU = 0.75
"""Claim 4: a smoothed curve "keeps" its maximum when its value at the largest w1 is
at least this fraction of the smoothed maximum."""
SMOOTH = 0.5
"""Claim 4: the curves are smoothed by a running mean over w1 ± this (a window of 11
cells on the paper's 0.1 grid), so that one noisy cell mean neither makes nor breaks
the maximum."""
SMALL_W2_CURVE = 0.2
"""Claim 4: "especially with a small target speed weight": one of the curves that
keep their maximum must have w2 ≤ this."""
W1_MIN = 0.3
"""Claim 5: no arrival for w1 below this."""
WEAK_CV = 0.25
"""Claim 6: steps depend weakly on w1 at a w2 when their coefficient of
variation over w1 is at most this."""
SMALL_W2 = 0.3
LARGE_W2 = 1.0
"""Claim 6: "small" w2 is ≤ 0.3; the "weak" dependence is tested at w2 ≥ 1."""
GROW_RHO = 0.2
"""Claim 7: contacts between moving robots grow "as both weights increase" when the
median over the lines of constant w1/w2 of their Spearman ρ with the weights' scale is
at least this."""
MOVING = "robot_robot_moving_episodes"
"""Claim 7's column: robot–robot episodes whose two robots were both moving (neither
had crashed before it). The results of ``reproduce`` today hold only
``robot_robot_episodes``, moving and wrecks together; without this column claim 7 is
not testable (docs/guide/reproduction.md, "The claims, as the paper words them")."""
LINE_CELLS = 3
"""Claim 7: a line of constant w1/w2 counts when it has this many cells."""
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

PAPER = {
    1: "The number of steps of reaching a goal depends very strongly on the weight of the "
       "speed of reaching the goal. By increasing the value of this weight the robots reach "
       "the goal faster.",
    2: "For a value w2 > 2.7 the robots do not reach the target at all. / The number of "
       "robots reaching the goal decreases as the weight of the speed of reaching the goal "
       "increases.",
    3: "For at least one robot to reach the goal, the collision avoidance speed weight must "
       "be at least two and a half times the goal achievement speed weight.",
    4: "As the collision avoidance speed weight increases, the number of robots reaching "
       "the target increases to a maximum and in many cases (especially with a small target "
       "speed weight) keeps this position (Figure 8)",
    5: "for a value less than 0.3 the robots do not reach the target at all.",
    6: "The number of steps to reach the goal does not depend as much on the collision "
       "avoidance speed weight, only in some cases (especially when the goal speed weight "
       "is small) the robots can go around the obstacle for a long time (Figure 9).",
    7: "But as both weights increase, the robots start colliding with each other due to "
       "the low sensitivity of the lidar.",
}
"""The paper's own sentence behind each claim (§5 and the conclusion, quoted)."""

BY_CONSTRUCTION = {
    1: "true by construction: the goal term's speed is w2 × the goal speed, so the trip's "
       "steps fall as 1/w2 until the top speed clips it; the check can fail only through "
       "a clip or crashes",
}
"""Claims the model makes true whatever its values: said beside the verdict."""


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

    @property
    def note(self) -> str:
        """Why a claim cannot fail (:data:`BY_CONSTRUCTION`), or empty."""
        return BY_CONSTRUCTION.get(self.number, "")

    @property
    def seeds_label(self) -> str:
        """``3/5 seeds`` (per-seed verdicts), or ``1 seed`` when only one ran."""
        return f"{self.seeds_holding}/{len(self.per_seed)} seeds" if self.per_seed else "1 seed"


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
    """PAPER[3]: no run with an arrival below the line w1 = 2.5 · w2 − 0.1, no
    exceptions. The number: the runs with an arrival below it."""
    arrived = df[df["arrived"] > 0]
    if arrived.empty:
        return Outcome(None, math.nan, "no run had an arrival")
    below = arrived[arrived[W1] < RATIO * arrived[W2] - RATIO_MARGIN - 1e-9]
    ratio = arrived[W1] / arrived[W2]
    low = below[W1] / below[W2]
    return Outcome(below.empty, float(len(below)),
                   f"{len(below)} of {len(arrived)} runs with an arrival have w1 < "
                   f"{RATIO:g} · w2 − {RATIO_MARGIN:g} (none allowed)"
                   + (f", in {below.groupby([W1, W2]).ngroups} cells, lowest w1/w2 "
                      f"{low.min():.2g}" if len(below) else "")
                   + f"; smallest w1/w2 with an arrival: {ratio.min():.2g} (paper 2.67)")


def smoothed(w1: np.ndarray, y: np.ndarray, half_width: float = SMOOTH) -> np.ndarray:
    """Running mean of ``y`` over the points with |w1 − w1_i| ≤ ``half_width``."""
    w1, y = np.asarray(w1, float), np.asarray(y, float)
    near = np.abs(w1[:, None] - w1[None, :]) <= half_width + 1e-9
    return (near * y[None, :]).sum(axis=1) / near.sum(axis=1)


def claim_4(df: pd.DataFrame) -> Outcome:
    """PAPER[4], on the Figure 8 curves (w2 = 0.1, 0.2, 1, 1.5 where present), each the
    cell means over w1 smoothed by :func:`smoothed`: a curve rises above its start and
    ends at ≥ PLATEAU × its smoothed maximum. Holds when at least half of the curves
    do, one of them at w2 ≤ SMALL_W2_CURVE. The number: the fraction that do."""
    cells = _cells(df, "arrived")
    results: dict[float, bool] = {}
    for w2 in FIGURE_8_W2:
        c = cells[np.isclose(cells[W2], w2)].sort_values(W1)
        if len(c) < 3:
            continue
        s = smoothed(c[W1].to_numpy(), c["arrived"].to_numpy())
        peak = s.max()
        results[w2] = bool(peak > s[0] and peak > 0 and s[-1] >= PLATEAU * peak)
    if not results:
        return Outcome(None, math.nan, "no Figure 8 series with 3 or more w1 values")
    frac = float(np.mean(list(results.values())))
    small = any(ok for w2, ok in results.items() if w2 <= SMALL_W2_CURVE + 1e-9)
    keep = [f"{w:g}" for w, ok in results.items() if ok]
    return Outcome(frac >= 0.5 and small, frac,
                   f"{len(keep)} of {len(results)} curves (smoothed over w1 ± {SMOOTH:g}) rise "
                   f"to a maximum and end at ≥ {PLATEAU:.0%} of it: w2 = "
                   f"{', '.join(keep) or 'none'} (needs half, one at w2 ≤ {SMALL_W2_CURVE:g})")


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
    """PAPER[7], along the lines of constant w1/w2 ("as both weights increase"): per
    line with LINE_CELLS or more cells, Spearman ρ between w2 (the weights' scale on
    the line) and the episodes between two *moving* robots (:data:`MOVING`); holds when
    the median ρ over lines is ≥ GROW_RHO. Episodes with a wreck (the rest of
    ``robot_robot_episodes``) are counted beside. The number: the median ρ (moving)."""
    if MOVING not in df.columns:
        all_rho = _line_rho(df, df["robot_robot_episodes"])
        return Outcome(None, math.nan,
                       f"not testable: the results lack {MOVING} (robot–robot episodes "
                       "between moving robots; today's results count wrecks with them); "
                       f"on all robot–robot episodes the median ρ along w1/w2 lines is "
                       f"{_num(all_rho[0])} over {all_rho[1]} lines")
    moving = pd.to_numeric(df[MOVING], errors="coerce")
    wrecks = pd.to_numeric(df["robot_robot_episodes"], errors="coerce") - moving
    rho, lines = _line_rho(df, moving)
    wreck_rho, _ = _line_rho(df, wrecks)
    if math.isnan(rho):
        return Outcome(None, math.nan, f"no line of constant w1/w2 with {LINE_CELLS}+ cells "
                                       "on which moving-robot contacts vary")
    return Outcome(rho >= GROW_RHO, rho,
                   f"median over {lines} lines of constant w1/w2 of ρ(w2, moving–moving "
                   f"episodes) = {rho:.2f} (threshold ≥ {GROW_RHO}); with a wreck: "
                   f"{_num(wreck_rho)}; mean per run {moving.mean():.2f} moving, "
                   f"{wrecks.mean():.2f} with a wreck")


def moving_episodes(events: pd.DataFrame) -> dict[str, int]:
    """Robot–robot episodes of one run's events table (``run --events``: ``step``,
    ``category``, ``robot``, ``other``, ``episode``, ``crash``) split into those between
    two moving robots and those with a wreck: a robot is a wreck from the step after its
    first crash event on (a contact that crashes both is still between moving robots).
    What :data:`MOVING` would hold; the sweep's results rows do not keep events."""
    crashed: dict[int, int] = {}
    for e in events[events["crash"].astype(bool)].itertuples(index=False):
        for r in _robots(e):
            crashed[r] = min(crashed.get(r, e.step), e.step)
    rr = events[events["category"] == "robot_robot"].sort_values("step")
    first = rr.drop_duplicates("episode")
    moving = sum(all(crashed.get(r, math.inf) >= e.step for r in _robots(e))
                 for e in first.itertuples(index=False))
    return {"moving": int(moving), "with_wreck": int(len(first) - moving)}


def _robots(e) -> list[int]:
    other = str(e.other)
    return [int(e.robot)] + ([int(other.split(":")[1])] if other.startswith("robot:") else [])


def _line_rho(df: pd.DataFrame, y: pd.Series) -> tuple[float, int]:
    """Median over lines of constant w1/w2 (LINE_CELLS+ cells) of ρ(w2, y), and the
    lines that gave a ρ."""
    key = (df[W1] / df[W2]).round(6)
    cells = df[[W1, W2]].assign(line=key).drop_duplicates().groupby("line").size()
    w2, ys = df[W2].to_numpy(), y.to_numpy()
    rhos = []
    for line, rows in df.groupby(key).indices.items():   # one pass: a 10,000-cell grid
        if cells[line] < LINE_CELLS:                      # has thousands of lines
            continue
        r = _rho(w2[rows], ys[rows])
        if not math.isnan(r):
            rhos.append(r)
    return (float(np.median(rhos)) if rhos else math.nan), len(rhos)


def _num(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.2f}"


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
    """A Markdown table: claim (and the paper's sentence), seeds on which it holds
    (per-seed verdicts first), the pooled verdict, the spread, the evidence."""
    lines = ["| # | Claim | Holds on seeds | Verdict (pooled) | Deciding number: mean ± sd "
             "over seeds | Evidence (pooled) |", "|---|---|---|---|---|---|"]
    for v in verdicts:
        if v.per_seed:
            m, s = v.spread
            seeds = f"{v.seeds_holding}/{len(v.per_seed)}"
            spread = "n/a" if math.isnan(m) else f"{m:.3g} ± {s:.2g}"
        else:
            seeds, spread = "-", "-"
        note = f" ({v.note})" if v.note else ""
        lines.append(f"| {v.number} | {v.claim} <br>*\"{PAPER[v.number]}\"* | {seeds} | "
                     f"**{v.label}**{note} | {spread} | {v.overall.detail} |")
    return "\n".join(lines) + "\n"


def verdicts_text(verdicts: list[Verdict]) -> str:
    """Plain text for the terminal: one block per claim, per-seed verdicts first."""
    out = []
    for v in verdicts:
        seeds = f"holds on {v.seeds_label}; pooled: " if v.per_seed else ""
        note = f"\n  ({v.note})" if v.note else ""
        out.append(f"claim {v.number}: {seeds}{v.label.upper()}\n  {v.claim}\n  "
                   f"paper: \"{PAPER[v.number]}\"\n  {v.overall.detail}{note}")
    return "\n".join(out)
