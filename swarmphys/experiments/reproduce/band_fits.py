"""Issue 21's band-aware fits of the kinematic twin, one per reading of the paper, and
their headline on fresh seeds over the whole known region: the settings both
``scripts/band_fit.py`` (which runs them) and the guide's tables (which a test
regenerates from ``docs/assets/reproduction/band_fit/``) share.

A fit sees :func:`fit_cells` (the stratified band sample less :data:`HOLD_OUT`) at
:data:`FIT_SEEDS`; its best complete trial is then run on every known cell at
:data:`EVAL_SEEDS`, seeds no fit saw, and the held-out blocks are scored from those
runs.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import calibrate as cal
from . import fit
from .paper import TABLE_1, TABLE_1_MEAN, TABLE_2, W1, W2, paper_cell
from .scoring import ALPHA, COUNTS, PAPER_ARRIVAL_CELLS, PAPER_RHO

SCENARIO = "paper/calibrated_kinematic"
"""The start of every fit: the kinematic twin of the first fits (seeds 1–3)."""
READINGS: dict[str, tuple[str, ...]] = {
    "default": (),
    "clip_avoid_collision": ("robots.clip=avoid_collision",),
    "rays_sum": ("behaviors.avoid_collision.rays=sum",),
    "side_obstacles": ("behaviors.avoid_collision.side=obstacles",),
    "falloff_linear": ("behaviors.avoid_collision.falloff=linear",),
}
"""Readings of the paper a fit can take (``--set`` texts on :data:`SCENARIO`; the
keys' equations are in docs/reference/model.md, "Readings of the paper")."""
RIGID_FITS = {"rigid": ("paper/calibrated_rigid", ()),
              "rigid_clip_avoid_collision": ("paper/calibrated_rigid",
                                             ("robots.clip=avoid_collision",))}
"""Studies on rigid bodies: name → (start scenario, ``--set`` texts). The same eight
values are fitted; the top force stays at the rigid twin's 3.6 N. Appended only: a
study's sampler seeds come from its place in ``[*READINGS, *RIGID_FITS]``."""
MORE_STARTS = {"rigid_clip_avoid_collision": ("rigid",)}
"""Studies whose first trials after the start scenario's values are the best complete
trials of these other studies (same loss): starts a fit may take because those studies
too saw only :func:`fit_cells` at :data:`FIT_SEEDS`. The short fit of the clip on rigid
bodies (``readings.py --model rigid fit``) is not one: its grid holds 27 cells of
:data:`HOLD_OUT`'s blocks."""


TARGETS = {"kinematic": {"mae": 1.2, "steps_err": 0.10},
           "rigid": {"mae": 1.0, "steps_err": 0.15}}
"""Issue 21's targets that differ between the contact models (mae over the 39 listed
cells, median steps error); the others are the same for both."""


def scenario_of(reading: str) -> str:
    return RIGID_FITS[reading][0] if reading in RIGID_FITS else SCENARIO


def overrides_of(reading: str) -> tuple[str, ...]:
    return RIGID_FITS[reading][1] if reading in RIGID_FITS else READINGS[reading]


def model_of(reading: str) -> str:
    """The contact model of a study's runs: the key of :data:`TARGETS`."""
    return "rigid" if reading in RIGID_FITS else "kinematic"


PARAMS = ("gain", "lidar_range", "obstacle_radius", "target_radius", "spacing", "max_speed",
          "crash_robot_robot", "crash_robot_obstacle")
"""The values fitted (:data:`.calibrate.PARAMS`' ranges): those of the first fit."""
FIT_SEEDS = (101, 102, 103)
EVAL_SEEDS = (201, 202, 203, 204, 205)
HOLD_OUT = ("7.5:8.9,2:2.6", "0.1:1,0.3:0.3")
"""Kept out of every fit: a Table 2 block (w1 7.5–8.9 × w2 2.0–2.6, 3 of Table 2's 23
rows, so 20 stay and ρ is still fitted) and Table 1's w2 = 0.3 row (3 of its 16)."""
LINES = (1.0, 2.0, 3.0, 5.0)
"""Claim 7's lines of constant w1/w2 ("as both weights increase"), each at
:data:`LINE_W2`, w1 = ratio × w2 up to 10."""
LINE_W2 = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
STARTUP = 24
"""Random draws (independent starts) after the start trial, before TPE models."""
SAMPLE, BAND_CELLS = 1000, 300


def folder(assets: Path, reading: str, loss: str = "score") -> Path:
    """A study's assets: ``<reading>/`` for the per-cell score loss of the first band
    fits, ``<loss>/<reading>/`` for another loss (``summed``)."""
    return assets / reading if loss == "score" else assets / loss / reading


def cell_weights(cells) -> list[float]:
    """The fit cells' weights in ``nll_sum`` (:func:`.fit.loss_cell_weights`, as
    ``calibrate --hold-out`` weighs them: the held-out blocks left out of the region)."""
    return fit.loss_cell_weights(cells, fit.SUMMED_WEIGHTS,
                                 [fit.parse_block(b) for b in HOLD_OUT])


def fit_cells() -> tuple[list, list]:
    """(cells fitted, cells of the sample held out)."""
    return fit.hold_out(fit.band_sample(SAMPLE, BAND_CELLS),
                        [fit.parse_block(b) for b in HOLD_OUT])


def line_cells() -> list[tuple[float, float]]:
    """(w1, w2) of claim 7's lines, rounded to the paper's 0.1 grid."""
    return [(round(r * w2, 1), w2) for r in LINES for w2 in LINE_W2 if r * w2 <= 10 + 1e-9]


def block_measures(df: pd.DataFrame, block: tuple[float, float, float, float]
                   ) -> dict[str, Any]:
    """A block of known cells on per-seed runs: its cells and listed rows, mae over the
    listed, mean arrivals on the zeros, arrival cells per seed (paper: its listed rows)
    and the log-likelihood per cell (add-α, :data:`.scoring.ALPHA`)."""
    a, b, lo, hi = block
    d = df[df[W1].between(a - 1e-9, b + 1e-9) & df[W2].between(lo - 1e-9, hi + 1e-9)]
    d = d.rename(columns={W1: "w1", W2: "w2"})
    rows = []
    for (w1, w2), g in d.groupby(["w1", "w2"]):
        c = paper_cell(float(w1), float(w2))
        if c is None:
            continue
        a = g["arrived"].to_numpy()
        steps = pd.to_numeric(g["last_arrival_step"], errors="coerce").dropna() \
            if "last_arrival_step" in g else pd.Series(dtype=float)
        rows.append({"listed": c.steps is not None, "paper": c.arrived, "mean": a.mean(),
                     "ll": math.log(((a == c.arrived).sum() + ALPHA) / (len(a) + COUNTS * ALPHA)),
                     "steps_err": abs(steps.median() - c.steps) / c.steps
                     if c.steps is not None and len(steps) else math.nan})
    r = pd.DataFrame(rows)
    per_seed = d[d["arrived"] > 0].groupby("seed").size().reindex(
        sorted(d["seed"].unique()), fill_value=0)
    listed, zeros = r[r["listed"]], r[~r["listed"]]
    return {"cells": len(r), "listed": int(len(listed)),
            "mae": float((listed["mean"] - listed["paper"]).abs().mean()) if len(listed)
            else math.nan,
            "zero_mean": float(zeros["mean"].mean()) if len(zeros) else math.nan,
            "arrival_cells": float(per_seed.mean()), "ll_per_cell": float(r["ll"].mean()),
            "ll": float(r["ll"].sum()),
            "listed_mean": float(listed["mean"].mean()) if len(listed) else math.nan,
            "paper_listed_mean": float(listed["paper"].mean()) if len(listed) else math.nan,
            "steps_err": float(listed["steps_err"].median()) if listed["steps_err"].notna().any()
            else math.nan,
            "low_w1_runs": int((d["w1"] < 0.3 - 1e-9).sum()),
            "low_w1_arrivals": int(((d["w1"] < 0.3 - 1e-9) & (d["arrived"] > 0)).sum())}


def fresh_fit_loss(df: pd.DataFrame, seeds: tuple[int, ...] = EVAL_SEEDS[:3],
                   loss: str = "score") -> dict[str, Any]:
    """The fit's own loss on the fit cells, recomputed on fresh seeds (as many as the fit
    had, :data:`FIT_SEEDS`' 3, so the nll's smoothing is the same): what the fit's loss
    is worth out of sample."""
    cells, _ = fit_cells()
    d = df[df["seed"].isin(seeds)]
    by = {k: g for k, g in d.groupby([W1, W2])}
    runs = [[{"arrived": int(r.arrived), "seed": int(r.seed),
              "robot_robot_episodes": r.robot_robot_episodes,
              "last_arrival_step": None if pd.isna(r.last_arrival_step)
              else float(r.last_arrival_step)}
             for r in by[(c.w1, c.w2)].itertuples(index=False)] for c in cells]
    m = fit.measures(cells, runs, cell_weights(cells))
    return {"loss": fit.loss(m, fit.LOSSES[loss]), "seeds": list(seeds),
            **{k: m[k] for k in ("nll", "rho", "steps_err", "claims_missed_seeds")}}


def trials_summary(trials: pd.DataFrame, top: int = 10, loss: str = "score") -> dict[str, Any]:
    """A study's trials: how many, their CPU time, the best complete one, the
    likelihood-ratio ranges (:func:`.calibrate.best_ranges`, δ = 1.92 / fit cells on the
    per-cell score loss, 1.92 nats on the summed one) and the spread (min … max) of each
    value over the ``top`` best complete trials."""
    done = trials[trials["state"] == "COMPLETE"].sort_values("loss")
    rows = [{**r, "state": "complete"} for r in done.to_dict("records")]
    cells = len(fit_cells()[0])
    best = done.iloc[0].to_dict()
    head = done.head(top)
    return {"trials": int(len(trials)), "complete": int(len(done)),
            "pruned": int((trials["state"] == "PRUNED").sum()),
            "cpu_s": float(trials["cpu_s"].sum()), "best": best, "fit_cells": cells,
            "ranges": cal.best_ranges(rows, PARAMS, cal.delta_for(cells) if loss == "score"
                                      else 1.92),
            "top": {p: (float(head[p].min()), float(head[p].max())) for p in PARAMS},
            "top_loss": (float(head["loss"].min()), float(head["loss"].max())),
            "best_number_by": _convergence(trials)}


def _convergence(trials: pd.DataFrame) -> list[tuple[int, float]]:
    """The best complete loss after 25, 50, 100, 150, 200 … finished trials."""
    t = trials.sort_values("number")
    out = []
    for n in (25, 50, 100, 150, 200, 250):
        part = t.head(n)
        ok = part[part["state"] == "COMPLETE"]
        if len(t) >= n and len(ok):
            out.append((n, float(ok["loss"].min())))
    return out


def load(assets: Path, reading: str, loss: str = "score") -> dict[str, Any] | None:
    """A reading's assets: its trials and its fresh runs (best trial), or None."""
    d = folder(assets, reading, loss)
    if not (d / "trials.csv").is_file() or not (d / "fresh_best.csv.gz").is_file():
        return None
    out = {"trials": pd.read_csv(d / "trials.csv"),
           "fresh": pd.read_csv(d / "fresh_best.csv.gz")}
    if (d / "fresh_start.csv.gz").is_file():
        out["start"] = pd.read_csv(d / "fresh_start.csv.gz")
    if (d / "profile.csv").is_file():
        out["profile"] = pd.read_csv(d / "profile.csv")
    if (d / "fit.json").is_file():
        import json

        out["sessions"] = json.loads((d / "fit.json").read_text(encoding="utf-8"))["sessions"]
    return out


def _n(x, fmt="{:.2f}") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) \
        else fmt.format(x)


def headline_markdown(runs: dict[str, pd.DataFrame]) -> str:
    """The targets per fitted reading on fresh seeds over the whole known region (the
    columns of ``runs``: label → per-seed runs)."""
    from .targets import fresh_measures

    f = {k: fresh_measures(df) for k, df in runs.items()}
    cols = list(runs)
    lines = ["| measure (paper; target) | " + " | ".join(cols) + " |",
             "|---|" + "---:|" * len(cols)]

    def row(label, cell):
        lines.append(f"| {label} | " + " | ".join(cell(f[c]) for c in cols) + " |")

    row("log-likelihood of the paper's table (95 % bootstrap over seeds)",
        lambda m: f"{m['ll']:.1f} ({m['ll_interval'][0]:.1f} … {m['ll_interval'][1]:.1f})")
    row("ceiling: a held-out seed of the model / the paper",
        lambda m: f"{m['ceiling']['own_mean']:.1f} / {m['ceiling']['paper_mean']:.1f}")
    row(f"arrival cells in one draw, mean / max (paper {PAPER_ARRIVAL_CELLS}; ≤ 78)",
        lambda m: f"{m['arrival_cells']['mean']:.1f} / {m['arrival_cells']['max']}")
    row("mae, 39 listed cells (≤ 1.2)", lambda m: f"{m['mae']:.2f}")
    row("Table 1 mean arrivals (4.62; within 1.0)", lambda m: f"{m['table_1_mean']:.2f}")
    row(f"ρ(w2, steps), Table 2's 23 cells ({PAPER_RHO}; ≤ −0.8)",
        lambda m: _n(m["rho"]) if math.isfinite(m["rho"])
        else f"n/a ({m['rho_cells']} of 23 arrive)")
    row("median \\|steps − paper\\| / paper, listed (≤ 10 %)",
        lambda m: _n(m["steps_err"], "{:.1%}"))
    row("runs with an arrival at w1 < 0.3 (0)",
        lambda m: f"{m['claim_5']['with_arrival']} of {m['claim_5']['runs']}")
    for n in range(1, 8):
        def claim(m, n=n):
            held, of, decided = m["claims"][n]
            return f"{held}/{of}" if decided else "not testable"
        row(f"claim {n}: seeds holding (≥ 4 of 5)", claim)
    return "\n".join(lines) + "\n"


def table_2_means(df: pd.DataFrame) -> tuple[float, float]:
    """Mean arrivals over Table 2's 23 listed cells (paper 1.30) and over Table 1's 16."""
    m = df.groupby([W1, W2])["arrived"].mean()
    return (float(np.mean([m[(r.w1, r.w2)] for r in TABLE_2])),
            float(np.mean([m[(r.w1, r.w2)] for r in TABLE_1])))


LABELS = {"start": "first fit (`paper/calibrated_kinematic`)", "default": "default, refit",
          "clip_avoid_collision": "`clip: avoid_collision`, refit",
          "rays_sum": "`rays: sum`, refit", "side_obstacles": "`side: obstacles`, refit",
          "falloff_linear": "`falloff: linear`, refit", "rigid": "rigid bodies, refit",
          "rigid_start": "first rigid twin (`paper/calibrated_rigid`)",
          "rigid_clip_avoid_collision": "rigid bodies, `clip: avoid_collision`, refit",
          "rigid_clip_avoid_collision_start": "first rigid twin, `clip: avoid_collision`"}


def label(reading: str, loss: str = "score") -> str:
    return LABELS[reading] if loss == "score" else f"{LABELS[reading]} ({loss} loss)"


def fits_markdown(assets: Path, readings, loss: str = "score") -> str:
    """Per reading: the study (trials, CPU, convergence), its best trial's loss on the
    fit seeds and on fresh seeds, and each fitted value with its uncertainty."""
    lines = ["| reading | trials (complete / pruned) | CPU | best loss after 25 / 50 / 100 "
             "/ 150 / 200 trials | best: loss on fit seeds 101–103 | the same cells, "
             "fresh seeds 201–203 | ρ fit / fresh |", "|---|---|---:|---|---:|---:|---:|"]
    values = ["| value | range | " + " | ".join(
        f"{label(r, loss)}: best (top 10 trials; within δ)" for r in readings) + " |",
        "|---|---|" + "---|" * len(readings)]
    sums = {}
    fmt = "{:.3f}" if loss == "score" else "{:.1f}"
    for r in readings:
        a = load(assets, r, loss)
        s = sums[r] = trials_summary(a["trials"], loss=loss)
        fresh = fresh_fit_loss(a["fresh"], loss=loss)
        conv = " / ".join(fmt.format(v) for _, v in s["best_number_by"]) or "– (< 25 trials)"
        lines.append(f"| {label(r, loss)} | {s['trials']} ({s['complete']} / {s['pruned']}) | "
                     f"{s['cpu_s'] / 60:.0f} min | {conv} | {fmt.format(s['best']['loss'])} | "
                     f"{fmt.format(fresh['loss'])} | {_n(s['best'].get('rho'))} / "
                     f"{_n(fresh['rho'])} |")
    for p in PARAMS:
        spec = cal.PARAMS[p]
        cells = []
        for r in readings:
            s = sums[r]
            lo, hi = s["top"][p]
            near = s["ranges"]["ranges"].get(p, (math.nan, math.nan))
            cells.append(f"{_g(s['best'][p])} ({_g(lo)} … {_g(hi)}; {_g(near[0])} … "
                         f"{_g(near[1])})")
        values.append(f"| `{p}` ({spec.key}) | {_g(spec.low)} … {_g(spec.high)} | "
                      + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n\n" + "\n".join(values) + "\n"


def _g(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


def held_out_markdown(runs: dict[str, pd.DataFrame]) -> str:
    """Each held-out block on fresh seeds (``runs``: label → per-seed runs)."""
    lines = ["| cells (fresh seeds 201–205) | " + " | ".join(runs) + " |",
             "|---|" + "---|" * len(runs)]
    for text in HOLD_OUT:
        block = fit.parse_block(text)
        m = {k: block_measures(df, block) for k, df in runs.items()}
        first = next(iter(m.values()))
        paper = sum(1 for r in (*TABLE_1, *TABLE_2) if fit.in_block(r, block))
        lines.append(
            f"| held out: w1 {block[0]:g}–{block[1]:g} × w2 {block[2]:g}–{block[3]:g} "
            f"({first['cells']} known cells, {first['listed']} listed; paper: {paper} "
            "arrival cells) | " + " | ".join(
                f"mae {v['mae']:.2f}, zeros {v['zero_mean']:.2f}, arrival cells "
                f"{v['arrival_cells']:.1f}, LL/cell {v['ll_per_cell']:.3f}"
                for v in m.values()) + " |")
    return "\n".join(lines) + "\n"


def claim_7_markdown(lines: dict[str, pd.DataFrame]) -> str:
    """Claim 7 on the runs along :data:`LINES` (label → runs with the moving-robot
    column): per-seed verdicts, and the pooled evidence (:func:`.claims.claim_7`)."""
    from .claims import MOVING, claim_7

    out = ["| scenario (lines w1/w2 = " + ", ".join(f"{r:g}" for r in LINES)
           + "; fresh seeds 201–205) | seeds holding | robot–robot episodes per run: "
           "moving / with a wreck | pooled evidence |", "|---|---:|---:|---|"]
    for label, df in lines.items():
        per = [claim_7(df[df["seed"] == s]) for s in sorted(df["seed"].unique())]
        pooled = claim_7(df)
        held = sum(o.holds is True for o in per)
        decided = sum(o.holds is not None for o in per)
        out.append(f"| {label} | {held}/{len(per)}" + ("" if decided == len(per) else
                                                         f" ({len(per) - decided} undecided)")
                   + f" | {df[MOVING].mean():.2f} / {df['with_wreck'].mean():.2f} | "
                   f"{pooled.detail} |")
    return "\n".join(out) + "\n"


def _mark(ok: bool) -> str:
    return "✓" if ok else "✗"


def targets_markdown(runs: dict[str, pd.DataFrame], f: dict[str, dict] | None = None,
                     model: str | dict[str, str] = "kinematic", held: bool = True) -> str:
    """Issue 21's targets table for each fit (label → its best trial's per-seed runs on
    every known cell at fresh seeds), each column judged by its ``model``'s targets
    (:data:`TARGETS`; one model for all, or label → model) through :func:`target_checks`.
    ``held``: the two blocks of :data:`HOLD_OUT` beside each column, scored from the same
    runs; without them (the guide's answer, both models in one table) a last row counts
    the targets each column meets. ``f``: the runs' :func:`.targets.fresh_measures`, when
    already computed."""
    from .targets import fresh_measures

    models = {k: model if isinstance(model, str) else model[k] for k in runs}
    f = f or {k: fresh_measures(df) for k, df in runs.items()}
    ok = {k: {name: met for name, met, _ in target_checks(f[k], models[k])} for k in runs}
    b = {k: [block_measures(df, fit.parse_block(bl)) for bl in HOLD_OUT]
         for k, df in runs.items()} if held else {}
    head = ["measure (paper)", "target"]
    for k in runs:
        head += ([f"{k}: fresh seeds 201–205, all 8 290 known cells",
                  f"{k}: held out — Table 2 block / Table 1's w2 = 0.3 row"] if held
                 else [k if isinstance(model, str) else f"{models[k]}: {k}"])
    lines = ["| " + " | ".join(head) + " |",
             "|---|---|" + ("---:|---|" if held else "---:|") * len(runs)]

    def target(key, text):
        """The target's text, one per model in the columns' order when they differ."""
        shown = dict.fromkeys(models.values())
        if len(shown) == 1:
            return text(TARGETS[next(iter(shown))][key])
        return " / ".join(f"{text(TARGETS[m][key])} {m}" for m in shown)

    def row(name, goal, check, whole, block=None):
        """``check``: the name of :func:`target_checks`' verdict that marks the cell."""
        cells = [name, goal]
        for k in runs:
            mark = " " + _mark(ok[k][check]) if check in ok[k] else ""
            cells.append(whole(f[k]) + mark)
            if held:
                cells.append(block(b[k]) if block else "–")
        lines.append("| " + " | ".join(cells) + " |")

    def blocks(text):
        return text if held else ""

    row(f"arrival cells in one draw, mean / max ({PAPER_ARRIVAL_CELLS}"
        + blocks("; blocks 3 / 3") + ")", "≤ 78",
        "arrival cells",
        lambda m: f"{m['arrival_cells']['mean']:.1f} / {m['arrival_cells']['max']}",
        lambda h: f"{h[0]['arrival_cells']:.1f} / {h[1]['arrival_cells']:.1f}")
    row("mean \\|arrivals − paper\\|, the 39 listed cells" + blocks(" (blocks: their 3 + 3)"),
        target("mae", lambda x: f"≤ {x:.1f}"), "mae", lambda m: f"{m['mae']:.2f}",
        lambda h: f"{h[0]['mae']:.2f} / {h[1]['mae']:.2f}")
    row("Table 1 mean arrivals (4.62" + blocks("; the held-out row's 3 cells: 3.00") + ")",
        "4.62 ± 1.0",
        "Table 1", lambda m: f"{m['table_1_mean']:.2f}",
        lambda h: f"– / {h[1]['listed_mean']:.2f}")
    row(f"ρ(w2, steps), Table 2's 23 cells ({PAPER_RHO}); needs ≥ 18 arriving", "≤ −0.8",
        "ρ", lambda m: f"{m['rho']:.2f}" if math.isfinite(m["rho"])
        else f"n/a ({m['rho_cells']} of 23 arrive)", lambda h: "– (3 cells) / –")
    row("median \\|steps − paper\\| / paper, listed cells",
        target("steps_err", lambda x: f"≤ {x * 100:.0f} %"), "steps error",
        lambda m: _n(m["steps_err"], "{:.1%}"),
        lambda h: f"{_n(h[0]['steps_err'], '{:.1%}')} / {_n(h[1]['steps_err'], '{:.1%}')}")
    row("runs with an arrival at w1 < 0.3 (0)", "0", "w1 < 0.3",
        lambda m: f"{m['claim_5']['with_arrival']} of {m['claim_5']['runs']}",
        lambda h: f"– / {h[1]['low_w1_arrivals']} of {h[1]['low_w1_runs']}")
    for n in range(1, 8):
        def claim(m, n=n):
            held_, of, decided = m["claims"][n]
            return f"{held_}/{of}" if decided else "not testable"
        row(f"claim {n}: seeds holding", "≥ 4 of 5", f"claim {n}", claim)
    row("log-likelihood of the paper's table (95 % bootstrap)" + blocks("; blocks: summed"),
        "–", None,
        lambda m: f"{m['ll']:.1f} ({m['ll_interval'][0]:.1f} … {m['ll_interval'][1]:.1f})",
        lambda h: f"{h[0]['ll']:.1f} / {h[1]['ll']:.1f}")
    if not held:
        lines.append("| targets met (the 6 measures and each claim a seed decides) | all | "
                     + " | ".join(f"{sum(v.values())} of {len(v)}" for v in ok.values()) + " |")
    return "\n".join(lines) + "\n"


PROFILE_CUT = 1.92
"""Nats above the best on the summed loss: the 95 % likelihood-ratio cut (χ²₁ / 2)."""


def profile_markdown(profiles: dict[str, pd.DataFrame]) -> str:
    """Per fit (label → ``profile.csv``) and fitted value: the best value, the loss's rise
    (nats) at each offset tried, and the values inside :data:`PROFILE_CUT` among the
    points tried (a slice: the others held at their best)."""
    offsets = sorted({float(u) for p in profiles.values() for u in p["offset"]})
    lines = ["| fit | value | best | " + " | ".join(f"{u:+.0%} of range" for u in offsets)
             + f" | within {PROFILE_CUT} nats (points tried) |",
             "|---|---|---:|" + "---:|" * len(offsets) + "---|"]
    for k, prof in profiles.items():
        for p in PARAMS:
            d = prof[prof["param"] == p]
            if d.empty:
                continue
            best, best_loss = float(d["best_value"].iloc[0]), float(d["best_loss"].iloc[0])
            rise = {float(r.offset): r.loss - best_loss for r in d.itertuples(index=False)}
            inside = [best] + [float(r.value) for r in d.itertuples(index=False)
                               if r.loss - best_loss <= PROFILE_CUT]
            lines.append(f"| {k} | `{p}` | {_g(best)} | " + " | ".join(
                _n(rise.get(u), "{:+.1f}") for u in offsets)
                + f" | {_g(min(inside))} … {_g(max(inside))} |")
    return "\n".join(lines) + "\n"


def target_checks(m: dict, model: str = "kinematic") -> list[tuple[str, bool, str]]:
    """Issue 21's targets (``model``'s, :data:`TARGETS`) on one fit's fresh-seed measures
    (:func:`.targets.fresh_measures`): per target its name, whether it is met, and the
    value against it, with by how much. Each claim a seed decides is a target (held on
    ≥ 4 of 5 seeds); one no seed decides is none."""
    t = TARGETS[model]
    out = []
    ac = m["arrival_cells"]
    out.append(("arrival cells", ac["max"] <= 78,
                f"arrival cells per draw max {ac['max']} (mean {ac['mean']:.1f}) against "
                f"≤ 78, {ac['max'] / PAPER_ARRIVAL_CELLS:.1f} × the paper's "
                f"{PAPER_ARRIVAL_CELLS}"))
    out.append(("mae", m["mae"] <= t["mae"],
                f"mae {m['mae']:.2f} against ≤ {t['mae']:.1f} ({m['mae'] - t['mae']:+.2f})"))
    gap = m["table_1_mean"] - TABLE_1_MEAN
    out.append(("Table 1", abs(gap) <= 1.0,
                f"Table 1 mean {m['table_1_mean']:.2f} against 4.62 ± 1 ({gap:+.2f})"))
    if math.isfinite(m["rho"]):
        out.append(("ρ", m["rho"] <= -0.8, f"ρ {m['rho']:.2f} against ≤ −0.8"))
    else:
        out.append(("ρ", False, f"ρ not reported ({m['rho_cells']} of 23 Table 2 cells "
                                "arrive, 18 needed)"))
    out.append(("steps error", m["steps_err"] <= t["steps_err"],
                f"steps error {m['steps_err']:.1%} against ≤ {t['steps_err'] * 100:.0f} %"))
    c5 = m["claim_5"]
    out.append(("w1 < 0.3", c5["with_arrival"] == 0,
                f"{c5['with_arrival']} of {c5['runs']} runs arriving at w1 < 0.3 against 0"))
    out += [(f"claim {n}", held >= 4, f"claim {n} on {held} of {of} seeds")
            for n, (held, of, decided) in m["claims"].items() if decided]
    return out


def verdict_markdown(f: dict[str, dict], model: str = "kinematic") -> str:
    """Per fit (label → :func:`.targets.fresh_measures` on fresh seeds), the targets met
    (:func:`target_checks`; the claims held not named) and, for each missed, by how
    much."""
    out = []
    for k, m in f.items():
        checks = target_checks(m, model)
        claims = [c for c in checks if c[0].startswith("claim ")]
        met = [text for name, ok, text in checks if ok and (name, ok, text) not in claims]
        missed = [text for name, ok, text in checks if not ok and (name, ok, text) not in claims]
        bad = [name.split()[1] for name, ok, _ in claims if not ok]
        if bad:
            missed.append("claim" + ("s " if len(bad) > 1 else " ") + ", ".join(bad)
                          + " on fewer than 4 of 5 seeds")
        out.append(f"- **{k}**: met — " + ("; ".join(met) or "none") + ". Missed — "
                   + ("; ".join(missed) or "none") + ".")
    return "\n".join(out) + "\n"
