"""``swarmphys reproduce``: run the paper's experiment over (w1, w2) and write
its tables, figures and claim verdicts beside the paper's numbers.

Output folder layout::

    results.csv            one row per run (sweep's format)
    table1.md, table2.md   the paper's tables with ours beside them
    figure6.png … figure9.png, heatmap_arrived.png, heatmap_steps.png, collisions.png
    claims.md, claims.json the seven claims, checked from results.csv
    run.json               grid, seeds, scenario hash, versions, wall time
    README.md              all of the above on one page
    sensitivity/           (with --sensitivity) one CSV per variant, sensitivity.md

With ``model="both"`` (:func:`reproduce_models`) each contact model gets that
layout in its own sub-folder (``kinematic/``, ``rigid/``), and the top folder
holds the comparison: ``table1.md``, ``table2.md`` (paper, kinematic, rigid side
by side), ``claims.md``, ``claims.json`` (verdict per model), ``run.json`` and
``README.md``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pandas as pd

from ...errors import UsageError
from ...output.report import atomic_write
from ...spec.loading import load_scenario
from .claims import check_claims, verdict_label, verdicts_markdown
from .figures import all_figures, save
from .paper import W1, W2
from .tables import paper_table, side_by_side, side_by_side_markdown, table_markdown

PAPER_SCENARIO = "paper/square9"
"""The paper's §4 set-up: a built-in scenario (:mod:`swarmphys.spec.catalog`)."""

QUICK_W1 = (0.1, 0.3, 0.6, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0)
QUICK_W2 = (0.1, 0.2, 0.3, 1.0, 1.5, 2.0, 2.5, 3.0)
QUICK_SEEDS = 3
FULL_RANGE = "0.1:10:0.1"
"""The paper's grid: both weights from 0.1 to 10 in steps of 0.1."""
FULL_SEEDS = 3

SENSITIVITY_W1 = (0.1, 0.3, 1.0, 4.0, 10.0)
SENSITIVITY_W2 = (0.1, 0.3, 1.0, 2.0, 3.0)
SENSITIVITY_SEEDS = 2
SENSITIVITY: dict[str, tuple[str, ...]] = {
    "baseline": (),
    "lidar range 0.25 m": ("robots.lidar.range=0.25",),
    "lidar range 1.0 m": ("robots.lidar.range=1.0",),
    "top speed 0.15 m/s": ("robots.max_speed=0.15",),
    "top speed 0.6 m/s": ("robots.max_speed=0.6",),
    "no crashes": ("collisions.crash_speed=null",),
    "crash above 0.05 m/s": ("collisions.crash_speed=0.05",),
    "avoidance gain ×0.5": ("behaviors.avoid_collision.gain=0.0005",),
    "avoidance gain ×2": ("behaviors.avoid_collision.gain=0.002",),
}
"""Variant name → overrides of the paper scenario, each run on the sensitivity grid."""


MODELS = ("kinematic", "rigid")
"""The contact models (``physics.contacts``) ``--model both`` compares, in column order."""
CALIBRATED = {m: f"paper/calibrated_{m}" for m in MODELS}
"""Contact model → the built-in scenario ``swarmphys calibrate`` fitted for it
(``reproduce --calibrated``; docs/guide/reproduction.md)."""
BOTH_NAMES = ["table1.md", "table2.md", "claims.md", "claims.json", "run.json", "README.md"]
"""The comparison files ``--model both`` writes into the top output folder."""


def output_names(sensitivity: bool = False, model: str | None = None) -> list[str]:
    """The files :func:`reproduce` (and with ``sensitivity``, :func:`sensitivity`) write
    into the output folder, relative to it; with ``model="both"``, those of
    :func:`reproduce_models`."""
    from .paper import FIGURES

    if model == "both":
        return BOTH_NAMES + [os.path.join(m, n) for m in MODELS
                             for n in output_names(sensitivity)]

    names = ["results.csv", "table1.md", "table2.md", "claims.md", "claims.json", "run.json",
             "score.json", "README.md", "heatmap_arrived.png", "heatmap_steps.png",
             "collisions.png"]
    names += [f"figure{spec.number}.png" for spec in FIGURES]
    if sensitivity:
        names.append(os.path.join("sensitivity", "sensitivity.md"))
        names += [os.path.join("sensitivity", _slug(n) + ".csv") for n in SENSITIVITY]
    return names


CLAIM_METRICS = ("arrived", "last_arrival_step", "robot_robot_episodes")
"""The metric columns the claims are checked on."""


def read_reproduction(path: str | os.PathLike) -> pd.DataFrame:
    """The finished runs of a results CSV of this experiment, as a DataFrame
    (:func:`swarmphys.experiments.results.read_results`, then :func:`check_table`, then
    :func:`~swarmphys.experiments.results.ok_rows`): unlike that general reader, it
    refuses another sweep's file and leaves out the failed runs. Named apart from it so
    the two contracts are not confused (issue 25)."""
    from ..results import ok_rows
    from ..results import read_results as read

    df = read(path)
    check_table(df, os.fspath(path))
    return ok_rows(df)


def check_table(df: pd.DataFrame, path: str) -> None:
    """Refuse, with :class:`UsageError`, a results table that does not sweep exactly
    (w1, w2) with numbers, or lacks a metric the claims need: another sweep's file."""
    from ..results import param_columns

    params = param_columns(df)
    if sorted(params) != sorted([W1, W2]):
        raise UsageError(f"{path}: not the results of `swarmphys reproduce`: it sweeps "
                         f"{', '.join(params) or 'nothing'}, the experiment sweeps exactly "
                         f"{W1} (w1) and {W2} (w2)")
    for column in params:
        if not pd.api.types.is_numeric_dtype(df[column]):
            raise UsageError(f"{path}: column {column} holds values that are not numbers")
    missing = [c for c in CLAIM_METRICS if c not in df.columns]
    if missing:
        raise UsageError(f"{path}: lacks the metric columns {', '.join(missing)}: not the "
                         "results of this swarmphys' `reproduce`")


def full_grid() -> tuple[list[float], list[float]]:
    from ..sweep import parse_values

    values = parse_values(FULL_RANGE)
    return list(values), list(values)


def run_grid(out_csv: str, w1s, w2s, *, seeds: int, scenario: str = PAPER_SCENARIO,
             overrides=(), jobs: int | None = None, progress: bool = True,
             resume: bool = False, first_seed: int | None = None) -> float:
    """Run the (w1, w2) grid into ``out_csv`` with :func:`swarmphys.experiments.sweep.run_sweep`
    (``resume``: run only what the file lacks; ``first_seed``: default the scenario's
    seed); returns the wall time, s."""
    from ..sweep import run_sweep

    t0 = time.perf_counter()
    run_sweep(scenario, {W1: list(w1s), W2: list(w2s)}, seeds=seeds, overrides=list(overrides),
              jobs=jobs, out=out_csv, progress=progress, resume=resume, seed=first_seed)
    return time.perf_counter() - t0


def parse_seeds(text: str | int | None) -> tuple[int | None, int | None]:
    """``reproduce --seeds``: a count ``N`` (N seeds from the scenario's seed on) or an
    inclusive range ``A-B`` (seeds A … B, SPEC §5) → (first seed or None, count); None
    gives (None, None), the default. Anything else is a one-line :class:`UsageError`."""
    if text is None:
        return None, None
    text = str(text).strip()
    first, dash, last = text.partition("-")
    try:
        if not dash:
            count = int(first)
            if count < 1:
                raise UsageError(f"--seeds {text}: expected at least 1")
            return None, count
        lo, hi = int(first), int(last)
    except ValueError:
        raise UsageError(f"--seeds {text}: expected a count N (e.g. 3) or a range of seeds "
                         "A-B (e.g. 4-8)") from None
    if lo > hi:
        raise UsageError(f"--seeds {text}: the range runs down; expected A-B with A ≤ B "
                         f"(e.g. {hi}-{lo})")
    return lo, hi - lo + 1


def added_overrides(scenario: str, overrides=(), model: str | None = None) -> list[str]:
    """The overrides :func:`model_overrides` adds to the user's (printed by ``reproduce``
    and written in run.json as ``added_overrides``)."""
    return model_overrides(scenario, overrides, model)[len(list(overrides)):]


def model_overrides(scenario: str, overrides=(), model: str | None = None) -> list[str]:
    """``overrides`` plus ``physics.contacts=<model>`` when the scenario (with
    ``overrides``) has another contact model; unchanged for ``model=None`` or when it
    already has that one, so ``--model rigid`` on the rigid paper scenario is today's run."""
    overrides = list(overrides)
    if model is None or load_scenario(scenario, overrides).physics.contacts == model:
        return overrides
    return [*overrides, f"physics.contacts={model}"]


def reproduce(out: str | os.PathLike, *, quick: bool = True, w1s=None, w2s=None,
              seeds: int | None = None, scenario: str = PAPER_SCENARIO, overrides=(),
              jobs: int | None = None, progress: bool = True, resume: bool = False,
              first_seed: int | None = None, added: list[str] | tuple = ()) -> dict[str, Any]:
    """Run the experiment and write every output into ``out``; returns run.json's data.
    ``resume``: continue an interrupted ``out/results.csv`` instead of refusing it.
    ``first_seed``: the first seed (default the scenario's); ``added``: the overrides of
    ``overrides`` that ``reproduce`` itself added (run.json's ``added_overrides``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if w1s is None or w2s is None:
        g1, g2 = (QUICK_W1, QUICK_W2) if quick else full_grid()
        w1s, w2s = w1s or g1, w2s or g2
    seeds = seeds or (QUICK_SEEDS if quick else FULL_SEEDS)
    csv_path = str(out / "results.csv")
    wall = run_grid(csv_path, w1s, w2s, seeds=seeds, scenario=scenario, overrides=overrides,
                    jobs=jobs, progress=progress, resume=resume, first_seed=first_seed)
    df = read_reproduction(csv_path)
    meta = {"scenario": os.path.relpath(scenario) if os.path.isabs(scenario) else scenario,
            "overrides": list(overrides), "added_overrides": list(added),
            "w1": [float(v) for v in w1s],
            "w2": [float(v) for v in w2s], "seeds": sorted(int(s) for s in df["seed"].unique()),
            "runs": int(len(df)), "jobs": jobs or os.cpu_count(), "wall_time_s": round(wall, 1),
            "cpu_time_s": round(float(df["wall_time_s"].sum()), 1),
            "scenario_hash": load_scenario(scenario, list(overrides)).digest(),
            "swarmphys_version": str(df["swarmphys_version"].iloc[0]),
            "pymunk_version": str(df["pymunk_version"].iloc[0])}
    write_outputs(df, out, meta)
    return meta


def write_outputs(df: pd.DataFrame, out: str | os.PathLike, meta: dict[str, Any]) -> None:
    """Tables, figures, claims and the summary page from a results table."""
    out = Path(out)
    tables = {n: table_markdown(paper_table(df, n), n) for n in (1, 2)}
    for n, text in tables.items():
        _write_text(out / f"table{n}.md", text)
    figures = all_figures(df)
    for stem, fig in figures.items():
        save(fig, out / f"{stem}.png")
    verdicts = check_claims(df)
    claims_md = verdicts_markdown(verdicts)
    _write_text(out / "claims.md", claims_md)
    _write_text(out / "claims.json", json.dumps(
        [{**asdict(v), "verdict": v.label, "seeds_holding": v.seeds_holding}
         for v in verdicts], indent=2, default=_json_default) + "\n")
    _write_text(out / "run.json", json.dumps(meta, indent=2) + "\n")
    scored = score_of(df)
    _write_text(out / "score.json", json.dumps(_plain(scored), indent=2) + "\n")
    _write_text(out / "README.md", summary_page(meta, tables, claims_md, list(figures)))


def score_of(df: pd.DataFrame) -> dict[str, Any] | None:
    """:func:`.scoring.score` of the runs, or None when none is at a cell the paper knows."""
    from .scoring import known_runs, score

    try:
        known_runs(df)
    except UsageError:
        return None
    return score(df)


def score_text(df: pd.DataFrame) -> str:
    """The scoring rule's block for the terminal (``reproduce``, ``--check``)."""
    from .scoring import score_text as text

    scored = score_of(df)
    return text(scored) if scored else "score: no run is at a cell the paper's tables know"


def select_seeds(df: pd.DataFrame, text: str | None, path: str) -> pd.DataFrame:
    """``--check --seeds``: a range A-B keeps those seeds (each must be in the file), a
    count N the file's first N seeds; None keeps all."""
    from .scoring import select_seeds as select

    first, count = parse_seeds(text)
    if count is None:
        return df
    have = sorted(int(s) for s in df["seed"].unique())
    if first is None:
        if count > len(have):
            raise UsageError(f"--seeds {text}: {path} has {len(have)} seed(s), "
                             f"{', '.join(map(str, have))}")
        return df[df["seed"].isin(have[:count])]
    return select(df, list(range(first, first + count)), path)


def _plain(x):
    """JSON-able data: NaN → None, numpy scalars → Python, tuples → lists."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def reproduce_models(out: str | os.PathLike, *, models=MODELS, scenario: str = PAPER_SCENARIO,
                     overrides=(), progress: bool = True,
                     scenarios: dict[str, str] | None = None, **kwargs) -> dict[str, Any]:
    """:func:`reproduce` once per contact model into ``out/<model>/`` (the same grid and
    seeds), then the side-by-side comparison into ``out``; returns its run.json data.
    ``scenarios`` (model → scenario, e.g. :data:`CALIBRATED`) gives each model its own
    scenario instead of ``scenario`` with ``physics.contacts`` switched."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    metas, dfs = {}, {}
    for model in models:
        if progress:
            print(f"reproduce: contact model {model}", flush=True)
        mine = scenarios[model] if scenarios else scenario
        metas[model] = reproduce(out / model, scenario=mine,
                                 overrides=model_overrides(mine, overrides, model),
                                 added=added_overrides(mine, overrides, model),
                                 progress=progress, **kwargs)
        dfs[model] = read_reproduction(out / model / "results.csv")
    named = list(dict.fromkeys(metas[m]["scenario"] for m in models))
    meta = {"models": list(models), "scenario": " and ".join(named),
            "overrides": list(overrides), "wall_time_s": round(
                sum(m["wall_time_s"] for m in metas.values()), 1), "per_model": metas}
    write_comparison(dfs, out, meta)
    return meta


def write_comparison(dfs: dict[str, pd.DataFrame], out: str | os.PathLike,
                     meta: dict[str, Any]) -> None:
    """Tables 1 and 2 with the paper and every model side by side, and the claims'
    verdict per model, from one results table per model."""
    out = Path(out)
    tables = {n: side_by_side_markdown(side_by_side(dfs, n), n, list(dfs)) for n in (1, 2)}
    for n, text in tables.items():
        _write_text(out / f"table{n}.md", text)
    verdicts = {m: check_claims(df) for m, df in dfs.items()}
    claims_md = verdicts_by_model_markdown(verdicts)
    _write_text(out / "claims.md", claims_md)
    _write_text(out / "claims.json", json.dumps(
        {m: [{"number": v.number, "claim": v.claim, "verdict": v.label,
              "seeds_holding": v.seeds_holding, "seeds": len(v.per_seed),
              "value": v.overall.value, "detail": v.overall.detail} for v in vs]
         for m, vs in verdicts.items()}, indent=2, default=_json_default) + "\n")
    _write_text(out / "run.json", json.dumps(meta, indent=2) + "\n")
    lines = ["# Reproduction of the paper's experiment: contact models side by side", "",
             f"Scenario `{meta['scenario']}`"
             + (f" with `{' '.join(meta['overrides'])}`" if meta["overrides"] else "")
             + "; the same grid and seeds for each model: "
             + "; ".join(f"[{m}]({m}/README.md) {meta['per_model'][m]['runs']} runs in "
                         f"{meta['per_model'][m]['wall_time_s']:.0f} s" for m in dfs) + ".",
             "", "## Claims", "", claims_md, "## Tables", "", tables[1], "", tables[2], "",
             "## Figures", ""]
    for m in dfs:
        lines += [f"### {m}", ""]
        lines += [f"![{m} {stem}]({m}/{stem}.png)" for stem in _figure_stems()]
        lines.append("")
    _write_text(out / "README.md", "\n".join(lines))


def _figure_stems() -> list[str]:
    return [os.path.splitext(n)[0] for n in output_names() if n.endswith(".png")]


def verdicts_by_model_markdown(verdicts: dict[str, list]) -> str:
    """One row per claim, one column per model: the seeds on which it holds, then the
    verdict on all seeds pooled."""
    models = list(verdicts)
    lines = ["| # | Claim | " + " | ".join(models) + " |", "|---|---|" + "---|" * len(models)]
    first = verdicts[models[0]]
    for i, v0 in enumerate(first):
        cells = []
        for m in models:
            v = verdicts[m][i]
            seeds = f"holds on {v.seeds_holding}/{len(v.per_seed)} seeds; " if v.per_seed else ""
            cells.append(f"{seeds}pooled **{v.label}**")
        lines.append(f"| {v0.number} | {v0.claim} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def summary_page(meta: dict[str, Any], tables: dict[int, str], claims_md: str,
                 figures: list[str]) -> str:
    lines = ["# Reproduction of the paper's experiment", "",
             f"Scenario `{meta['scenario']}`"
             + (f" with `{' '.join(meta['overrides'])}`" if meta["overrides"] else "")
             + f"; {meta['runs']} runs: w1 ∈ {{{_vals(meta['w1'])}}} × "
               f"w2 ∈ {{{_vals(meta['w2'])}}}, seeds {meta['seeds']}; "
               f"wall time {meta['wall_time_s']:.0f} s on {meta['jobs']} processes "
               f"({meta['cpu_time_s']:.0f} s of simulation); swarmphys "
               f"{meta['swarmphys_version']}, pymunk {meta['pymunk_version']}.", "",
             "## Claims", "", claims_md, "## Tables", "", tables[1], "", tables[2], "",
             "## Figures", ""]
    lines += [f"![{stem}]({stem}.png)" for stem in figures]
    return "\n".join(lines) + "\n"


def _vals(v: list[float], most: int = 12) -> str:
    if len(v) > most:
        return f"{v[0]:g} … {v[-1]:g} ({len(v)} values)"
    return ", ".join(f"{x:g}" for x in v)


def _json_default(x):
    if isinstance(x, float) and math.isnan(x):
        return None
    if hasattr(x, "item"):
        return x.item()
    raise TypeError(type(x))


def _write_text(path: Path, text: str) -> None:
    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    atomic_write(path, write)


# --- sensitivity ------------------------------------------------------------------


def sensitivity(out: str | os.PathLike, *, variants: dict[str, tuple[str, ...]] | None = None,
                w1s=SENSITIVITY_W1, w2s=SENSITIVITY_W2, seeds: int = SENSITIVITY_SEEDS,
                scenario: str = PAPER_SCENARIO, overrides=(), jobs: int | None = None,
                progress: bool = True, resume: bool = False) -> str:
    """Each variant's grid into ``out/sensitivity/``; returns the Markdown verdict table
    (also written to ``sensitivity.md``): one row per claim, one column per variant."""
    folder = Path(out) / "sensitivity"
    folder.mkdir(parents=True, exist_ok=True)
    variants = SENSITIVITY if variants is None else variants
    cols: dict[str, list] = {}
    arrived: dict[str, float] = {}
    walls: dict[str, float] = {}
    for name, sets in variants.items():
        csv_path = str(folder / (_slug(name) + ".csv"))
        if progress:
            print(f"sensitivity: {name}", flush=True)
        walls[name] = run_grid(csv_path, w1s, w2s, seeds=seeds, scenario=scenario,
                               overrides=tuple(overrides) + tuple(sets), jobs=jobs,
                               progress=progress, resume=resume)
        df = read_reproduction(csv_path)
        cols[name] = check_claims(df)
        arrived[name] = float(df["arrived"].mean())
    names = list(variants)
    head = "| Claim | " + " | ".join(
        f"{n}{' (`' + ' '.join(variants[n]) + '`)' if variants[n] else ''}" for n in names) + " |"
    lines = [f"Grid w1 ∈ {{{_vals(list(w1s))}}} × w2 ∈ {{{_vals(list(w2s))}}}, {seeds} seeds "
             "per variant; each cell: verdict on all seeds (seeds on which it holds).", "",
             head, "|---|" + "---|" * len(names)]
    for i in range(len(next(iter(cols.values())))):
        v0 = cols[names[0]][i]
        cells = [f"{verdict_label(cols[n][i].overall.holds)} "
                 f"({cols[n][i].seeds_holding}/{len(cols[n][i].per_seed)})" for n in names]
        lines.append(f"| {v0.number}. {v0.claim} | " + " | ".join(cells) + " |")
    lines.append("| mean robots arrived per run | "
                 + " | ".join(f"{arrived[n]:.2f}" for n in names) + " |")
    lines.append("| wall time, s | " + " | ".join(f"{walls[n]:.0f}" for n in names) + " |")
    text = "\n".join(lines) + "\n"
    _write_text(folder / "sensitivity.md", text)
    return text


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name.replace("×", "x")).strip("_")
