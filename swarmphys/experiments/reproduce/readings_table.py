"""Issue 21's readings table: each reading of the paper alone, then the pairs of the
best, in both contact models (the kinematic twin and the rigid one), uncalibrated and
after a short calibration, on one band-aware grid at fresh seeds. ``scripts/readings.py``
runs them; the guide's tables ("Readings tried") are :func:`table_markdown` of
``docs/assets/reproduction/readings/grid/`` (kinematic) and ``grid_rigid/`` (rigid), which
a test regenerates and compares.

A short calibration is ``calibrate``'s score loss (:data:`.fit.SCORE_WEIGHTS`) on the
grid's known cells at :data:`FIT_SEEDS`, over :data:`.band_fits.PARAMS`, for
:data:`TRIALS` trials (the start scenario's values first, so the fit never ends worse
than it began on its own seeds); its best trial is then run at :data:`EVAL_SEEDS`.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import pandas as pd

from .paper import TABLE_1, TABLE_2, paper_cell

SINGLES: dict[str, tuple[str, ...]] = {
    "default": (),
    "falloff_inverse_square": ("behaviors.avoid_collision.falloff=inverse_square",),
    "falloff_linear": ("behaviors.avoid_collision.falloff=linear",),
    "rays_sum": ("behaviors.avoid_collision.rays=sum",),
    "side_obstacles": ("behaviors.avoid_collision.side=obstacles",),
    "clip_avoid_collision": ("robots.clip=avoid_collision",),
    "clip_move_to_goal": ("robots.clip=move_to_goal",),
    "over_unarrived": ("leader.over=unarrived",),
    "over_all": ("leader.over=all",),
    "on_crash_continue": ("collisions.on_crash=continue",),
    "on_arrival_stop": ("target.on_arrival=stop",),
    "detection_step": ("physics.detection=step",),
}
"""Each reading alone (``--set`` texts on ``paper/calibrated_kinematic``; the keys'
equations are in docs/reference/model.md, "Readings of the paper")."""
PAIRS: tuple[tuple[str, str], ...] = (
    ("falloff_linear", "rays_sum"),
    ("falloff_linear", "side_obstacles"),
    ("rays_sum", "side_obstacles"),
    ("clip_avoid_collision", "falloff_linear"),
    ("clip_avoid_collision", "rays_sum"),
    ("clip_avoid_collision", "side_obstacles"),
)
"""The pairs of the best singles, uncalibrated: the three with the highest
log-likelihood (``falloff: linear``, ``rays: sum``, ``side: obstacles``) with each
other, and each with ``clip: avoid_collision``, the one single near the paper's
ρ(w2, steps) (the guide's table)."""
FITTED: tuple[str, ...] = (
    "default", "clip_avoid_collision", "rays_sum", "clip_avoid_collision+rays_sum",
    "clip_avoid_collision+side_obstacles", "side_obstacles", "falloff_linear")
"""The rows that get a short calibration, in the order they were run (as far as the
shared machine's CPU allowed; the guide says which ran): the default, the singles
nearest the paper's steps (``clip: avoid_collision``) and Table 2's count
(``rays: sum``), their pairs, then the other best singles. ``on_crash_continue`` and
``falloff: inverse_square`` are ruled out uncalibrated (claim 5: 50 and 24 of 50 runs at
w1 < 0.3 arrive); ``detection: step`` is the default bit for bit."""
SCENARIOS = {"kinematic": "paper/calibrated_kinematic", "rigid": "paper/calibrated_rigid"}
"""Each model's base: its calibrated twin, every reading switched on from it with its
fitted values kept (fitted under the default reading)."""
SCENARIO = SCENARIOS["kinematic"]
FOLDERS = {"kinematic": "grid", "rigid": "grid_rigid"}
"""Each model's assets under ``docs/assets/reproduction/readings/``."""
NOT_RIGID = {"detection_step": "`physics.detection: step` is a key of kinematic contacts "
             "only: rigid bodies need their substeps, since pymunk's solver pushes "
             "overlapping bodies apart within them, and validation refuses the key "
             "with `physics.contacts: rigid`"}
"""Readings with no rigid row, and why (the guide says it beside the rigid table)."""
EVAL_SEEDS = (201, 202, 203, 204, 205)
FIT_SEEDS = (101, 102)
TRIALS = 20
"""Trials of a short calibration: the start values, then random draws and TPE."""
STARTUP = 8

GRID_W1 = (0.1, 0.3, 0.6, 0.8, 1.0, 2.5, 6.0, 7.8, 9.5, 10.0)
GRID_W2 = (0.1, 0.2, 0.3, 0.6, 1.0, 1.5, 2.0, 2.2, 2.6, 3.2)
BLOCK_W1 = (7.8, 8.6, 8.8, 9.0, 9.1, 9.2, 9.3, 9.4, 9.5, 9.6, 9.8, 9.9, 10.0)
BLOCK_W2 = (2.0, 2.1, 2.2, 2.3, 2.4, 2.5, 2.6)


def readings(model: str = "kinematic") -> dict[str, tuple[str, ...]]:
    """Every row of ``model``'s table: the singles, then each pair as ``a+b``; on rigid
    bodies without those of :data:`NOT_RIGID`."""
    rows = {**SINGLES, **{f"{a}+{b}": (*SINGLES[a], *SINGLES[b]) for a, b in PAIRS}}
    if model == "rigid":
        rows = {k: v for k, v in rows.items() if not set(k.split("+")) & set(NOT_RIGID)}
    return rows


def full_studies(model: str, names) -> list[str]:
    """The ``band_fit.py`` studies (:mod:`.band_fits`) that are full calibrations of
    these rows: a kinematic row's reading of the same name, a rigid row's
    ``rigid_<name>`` study."""
    from .band_fits import READINGS, RIGID_FITS

    studies = READINGS if model == "kinematic" else RIGID_FITS
    keys = [n if model == "kinematic" else f"rigid_{n}" for n in names]
    return [k for k in keys if k in studies]


def grid() -> list[tuple[float, float]]:
    """The grid: 10 × 10 cells spanning both tables and the band (w1 ≥ 6, w2 = 2–3.5),
    Table 2's block (its 13 w1 × w2 2.0–2.6, all 23 listed cells, so ρ is defined) and
    Table 1's 16 listed cells; sorted, each once."""
    cells = {(a, b) for a in GRID_W1 for b in GRID_W2}
    cells |= {(a, b) for a in BLOCK_W1 for b in BLOCK_W2}
    cells |= {(r.w1, r.w2) for r in TABLE_1}
    return sorted(cells)


def known_grid():
    """The grid's cells the paper knows (:class:`.paper.KnownCell`): what a fit sees."""
    return [c for c in (paper_cell(a, b) for a, b in grid()) if c is not None]


COLUMNS = ("arrived", "last_arrival_step", "robot_robot_episodes")


def run_grid(scenario: str, overrides, cells, seeds) -> tuple[pd.DataFrame, int]:
    """Every cell (w1, w2) at every seed through ``swarmphys.run_batch``: one row a run
    (the weights, seed, :data:`COLUMNS`, status), and how many runs left the compiled
    path (0 expected for the kinematic twin; all of them on rigid bodies, which
    ``run_batch`` runs one by one as ``Simulation.run()``)."""
    import swarmphys
    from swarmphys.output.report import flat_metrics

    from .paper import W1, W2

    seeds = list(seeds)
    reps = swarmphys.run_batch(scenario, seeds=seeds, overrides=[
        [*overrides, f"{W1}={a}", f"{W2}={b}"] for a, b in cells])
    rows, general = [], 0
    for i, r in enumerate(reps):
        (a, b), seed = cells[i // len(seeds)], seeds[i % len(seeds)]
        m = flat_metrics(r)
        general += r.get("step_path") != "compiled"
        rows.append({W1: a, W2: b, "seed": seed, **{k: m.get(k) for k in COLUMNS},
                     "status": "ok"})
    return pd.DataFrame(rows), general


def load(assets: Path, name: str, kind: str) -> pd.DataFrame | None:
    """A reading's runs, ``kind`` "start" (uncalibrated) or "fit" (its best trial)."""
    f = assets / name / f"{kind}.csv.gz"
    return pd.read_csv(f) if f.is_file() else None


def measures(df: pd.DataFrame) -> dict[str, Any]:
    """The table's measures of one reading's runs (:func:`.targets.fresh_measures`)."""
    from .targets import fresh_measures

    return fresh_measures(df)


@functools.cache
def row_measures(assets: Path, name: str, kind: str) -> dict[str, Any] | None:
    """:func:`measures` of a row's saved runs, once a process (the guide's blocks read
    each row more than once; a bootstrap each time)."""
    df = load(assets, name, kind)
    return None if df is None else measures(df)


def _claims(m: dict) -> str:
    out = []
    for n in range(1, 8):
        held, of, decided = m["claims"][n]
        out.append(str(held) if decided else "–")
    return " · ".join(out)


def _row(name: str, kind: str, m: dict, trials: pd.DataFrame | None) -> str:
    ll = f"{m['ll']:.0f} ({m['ll_interval'][0]:.0f} … {m['ll_interval'][1]:.0f})"
    rho = (f"{m['rho']:.2f}" if math.isfinite(m["rho"]) else f"n/a ({m['rho_cells']}/23)")
    fit = "–" if trials is None else f"{len(trials)} trials, loss " \
        f"{trials.loc[0, 'loss']:.3f} → {trials['loss'].min():.3f}"
    label = f"`{name.replace('+', '` + `')}`"
    return (f"| {label} | {'short fit' if kind == 'fit' else 'as fitted to default'} | "
            f"{fit} | {ll} | {m['arrival_cells']['mean']:.1f} / {m['arrival_cells']['max']} | "
            f"{m['mae']:.2f} | {m['table_1_mean']:.2f} | {rho} | "
            f"{m['steps_err']:.1%} | {m['claim_5']['with_arrival']}/{m['claim_5']['runs']} | "
            f"{_claims(m)} |")


def paper_row() -> str:
    return "| paper | – | – | – | 39 | 0 | 4.62 | −0.97 | – | 0 | – |"


def table_markdown(assets: Path, model: str = "kinematic") -> str:
    """The guide's readings table of ``model`` from its assets: per reading,
    uncalibrated and after its short fit (where run)."""
    lines = ["| reading | values | short calibration (trials; loss start → best, fit "
             "seeds) | log-likelihood (95 % bootstrap) | arrival cells per draw, mean / "
             "max | mae, 39 listed | Table 1 mean | ρ(w2, steps) | steps error | runs "
             "arriving at w1 < 0.3 | claims 1 · 2 · … · 7: seeds holding of 5 |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|", paper_row()]
    for name in readings(model):
        for kind in ("start", "fit"):
            m = row_measures(assets, name, kind)
            if m is None:
                continue
            trials = None
            if kind == "fit":
                trials = pd.read_csv(assets / name / "trials.csv")
            lines.append(_row(name, kind, m, trials))
    return "\n".join(lines) + "\n"


def table_2_cells() -> int:
    """How many of Table 2's listed cells the grid holds (all 23)."""
    g = set(grid())
    return sum((r.w1, r.w2) in g for r in TABLE_2)


VALUE_COLUMNS = (("gain", "gain, m²/s", 1, "{:.2e}"),
                 ("lidar_range", "lidar, m", 1, "{:.2f}"),
                 ("obstacle_radius", "obstacle r, m", 1, "{:.2f}"),
                 ("target_radius", "target r, m", 1, "{:.2f}"),
                 ("spacing", "spacing, m", 1, "{:.2f}"),
                 ("max_speed", "top speed, m/s", 1, "{:.3f}"),
                 ("crash_robot_robot", "crash r–r, mm/s", 1e3, "{:.1f}"),
                 ("crash_robot_obstacle", "crash r–o, mm/s", 1e3, "{:.1f}"))
"""The fitted values as the short-fit tables show them: name, header, scale, format."""


def _values(v: dict) -> str:
    return " | ".join(f.format(v[k] * s) for k, _, s, f in VALUE_COLUMNS)


def fit_meta(assets: Path, name: str) -> dict | None:
    """A row's ``fit.json`` (its short fit's best values, trials and CPU), or None."""
    import json

    f = assets / name / "fit.json"
    return json.loads(f.read_text(encoding="utf-8")) if f.is_file() else None


def targets_met(m: dict, model: str) -> tuple[int, int]:
    """Issue 21's targets met on fresh seeds, of those that apply
    (:func:`.band_fits.target_checks`)."""
    from .band_fits import target_checks

    checks = target_checks(m, model)
    return sum(ok for _, ok, _ in checks), len(checks)


def _short_claims(m: dict) -> str:
    return "·".join(str(h) if d else "–" for h, _, d in (m["claims"][n] for n in range(1, 8)))


def _rho(m: dict) -> str:
    return f"{m['rho']:.2f}" if math.isfinite(m["rho"]) else f"n/a ({m['rho_cells']}/23)"


def fit_ranking(assets: Path, model: str) -> list[tuple[str, int, float]]:
    """The fitted rows, best fresh-seed result first: most of issue 21's targets met
    by the short fit's best trial at :data:`EVAL_SEEDS`, then the highest
    log-likelihood (name, targets met, log-likelihood)."""
    out = []
    for name in FITTED:
        m = row_measures(assets, name, "fit")
        if m is not None:
            out.append((name, targets_met(m, model)[0], m["ll"]))
    return sorted(out, key=lambda r: (-r[1], -r[2]))


def fits_markdown(assets: Path, model: str, start: dict) -> str:
    """The guide's account of ``model``'s short fits, from the assets: the values each
    chose beside ``start`` (its twin's), then per row of :data:`FITTED` the trials, the
    CPU, and start → fit on the fresh seeds (or that it was not fitted), and the two
    rows with the best fresh-seed result (:func:`fit_ranking`)."""
    head = " | ".join(h for _, h, _, _ in VALUE_COLUMNS)
    lines = [f"| row | trials | loss start → best (trial) | {head} |",
             "|---|---:|---|" + "---:|" * len(VALUE_COLUMNS),
             f"| start (`{SCENARIOS[model]}`) | – | – | {_values(start)} |"]
    words = []
    for name in FITTED:
        meta, label = fit_meta(assets, name), f"`{name.replace('+', '` + `')}`"
        if meta is None:
            words.append(f"- {label}: not fitted (no CPU left for it this session).")
            continue
        trials = pd.read_csv(assets / name / "trials.csv")
        lines.append(f"| {label} | {len(trials)} | {trials.loc[0, 'loss']:.3f} → "
                     f"{trials['loss'].min():.3f} ({meta['best_trial']}) | "
                     f"{_values(meta['values'])} |")
        a, b = (row_measures(assets, name, k) for k in ("start", "fit"))
        (ta, n), (tb, _) = targets_met(a, model), targets_met(b, model)
        cpu = meta.get("trials_cpu_s", meta["fit_cpu_s"])
        words.append(
            f"- {label}: {len(trials)} trials, {cpu:,.0f} s of CPU, then {meta['cpu_s']:,.0f} s "
            f"for its best trial's fresh runs. Start → fit on seeds 201–205: "
            f"log-likelihood {a['ll']:.0f} → {b['ll']:.0f}, arrival cells a draw "
            f"{a['arrival_cells']['mean']:.1f} → {b['arrival_cells']['mean']:.1f} (max "
            f"{a['arrival_cells']['max']} → {b['arrival_cells']['max']}), mae {a['mae']:.2f} → "
            f"{b['mae']:.2f}, Table 1 {a['table_1_mean']:.2f} → {b['table_1_mean']:.2f}, "
            f"ρ {_rho(a)} → {_rho(b)}, runs arriving at w1 < 0.3 "
            f"{a['claim_5']['with_arrival']} → {b['claim_5']['with_arrival']} of "
            f"{b['claim_5']['runs']}, claims 1–7 held on {_short_claims(a)} → "
            f"{_short_claims(b)} seeds; targets met {ta} → {tb} of {n}.")
    best = fit_ranking(assets, model)[:2]
    if best:
        words.append("- **Best on fresh seeds** (most targets met, then log-likelihood): "
                     + " and ".join(f"`{n.replace('+', '` + `')}` ({t} targets, "
                                    f"log-likelihood {ll:.0f})" for n, t, ll in best)
                     + ": the candidates for a full calibration ("
                     + (", ".join(f"`band_fit.py fit {k}`" for k in started) + " started"
                        if (started := full_studies(model, [n for n, _, _ in best]))
                        else "none started") + ").")
    return "\n".join(lines) + "\n\n" + "\n".join(words) + "\n"
