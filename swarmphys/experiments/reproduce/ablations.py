"""Issue 21's "What physics changes": each mechanism that separates the two calibrated
scenarios, as statistics over fresh seeds, beside an ablation: the same cells and seeds
with that mechanism switched off. ``scripts/physics_ablation.py`` runs the ablations;
the mechanisms' own runs are the fresh-seed assets (``docs/assets/reproduction/fresh/
runs_<model>.csv.gz``, seeds 4–8, which no fit saw). The guide's table is
:func:`table_markdown` of those files, which a test regenerates and compares.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from .paper import TABLE_1, TABLE_2, W1, W2
from .scoring import RHO_MIN_CELLS, _rho

SEEDS = (4, 5, 6, 7, 8)
"""The fresh seeds of ``fresh/runs_<model>.csv.gz``."""
TABLE_1_CELLS = tuple((r.w1, r.w2) for r in TABLE_1)
ZERO_CELLS = ((0.1, 0.1), (0.2, 0.1), (0.1, 0.2), (0.3, 0.2), (0.4, 0.2), (0.1, 0.3),
              (0.3, 0.3), (0.5, 0.3))
"""Known zeros of Table 1's region below the ratio rule (w1 < 2.5·w2 − 0.1; claims 3
and 5), where a slow swarm that survives touching the obstacle can arrive."""
TABLE_2_CELLS = tuple((r.w1, r.w2) for r in TABLE_2)


class Ablation(NamedTuple):
    name: str
    model: str
    mechanism: str
    off: str
    overrides: tuple[str, ...]
    cells: tuple[tuple[float, float], ...]


ABLATIONS = (
    Ablation("rigid_touch", "rigid",
             "an obstacle touch below 6.2 cm/s is survived and pushed back",
             "every touch crashes (3.0 mm/s, the kinematic fit's)",
             ("collisions.crash_speed.robot_obstacle=0.003047393617736388",),
             (*TABLE_1_CELLS, *ZERO_CELLS, *TABLE_2_CELLS)),
    Ablation("rigid_crash", "rigid",
             "an obstacle touch above 6.2 cm/s crashes",
             "no obstacle touch crashes (1 m/s, above every speed reached)",
             ("collisions.crash_speed.robot_obstacle=1.0",), TABLE_2_CELLS),
    Ablation("kinematic_touch", "kinematic",
             "every obstacle touch crashes (3.0 mm/s); nothing pushes back",
             "touches below 6.2 cm/s survive (the rigid fit's), still no push-back",
             ("collisions.crash_speed.robot_obstacle=0.06221668776864172",),
             (*TABLE_1_CELLS, *ZERO_CELLS, *TABLE_2_CELLS)),
    Ablation("kinematic_clip", "kinematic",
             "the top speed 0.196 m/s clips the summed command",
             "top speed 0.6 m/s (the fit range's top)",
             ("robots.max_speed=0.6",),
             (*TABLE_1_CELLS, *ZERO_CELLS, *TABLE_2_CELLS)),
)
"""Each mechanism, its model, and the ``--set`` texts that switch it off."""
SETS = {"Table 1 (16 listed cells)": TABLE_1_CELLS,
        "zeros below the ratio rule (8 cells)": ZERO_CELLS,
        "Table 2 (23 listed cells)": TABLE_2_CELLS}


def cells_of(df: pd.DataFrame, cells) -> pd.DataFrame:
    keep = {(round(a, 3), round(b, 3)) for a, b in cells}
    at = list(zip(df[W1].round(3), df[W2].round(3)))
    return df[[c in keep for c in at]]


def stats(df: pd.DataFrame) -> dict:
    """Per-seed means over the cells (mean arrivals a cell; share of runs with an
    arrival), their mean and range over the seeds; on Table 2's cells ρ(w2, steps)
    (each cell's median last-arrival step over its seeds) and the median steps at
    w2 = 2.0 and at w2 ≥ 2.5."""
    per_seed = df.groupby("seed")["arrived"].mean()
    share = df.groupby("seed")["arrived"].apply(lambda a: float((a > 0).mean()))
    out = {"mean": float(per_seed.mean()), "lo": float(per_seed.min()),
           "hi": float(per_seed.max()), "share": float(share.mean()),
           "runs": int(len(df)), "with_arrival": int((df["arrived"] > 0).sum())}
    steps = pd.to_numeric(df["last_arrival_step"], errors="coerce")
    med = df.assign(_s=steps)[df["arrived"] > 0].groupby([W1, W2])["_s"].median()
    if len(med) >= 3:
        w2 = np.array([k[1] for k in med.index])
        out["rho"] = _rho(w2, med.to_numpy())
        out["rho_cells"] = int(len(med))
        low, high = med[w2 <= 2.0 + 1e-9], med[w2 >= 2.5 - 1e-9]
        out["steps_2"] = float(low.median()) if len(low) else math.nan
        out["steps_25"] = float(high.median()) if len(high) else math.nan
    return out


def load(assets: Path, a: Ablation) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(mechanism on, off): the fresh runs of the model at the ablation's cells, and the
    ablation's own runs."""
    on = pd.read_csv(assets / "fresh" / f"runs_{a.model}.csv.gz")
    off = pd.read_csv(assets / "physics" / f"ablation_{a.name}.csv.gz")
    return cells_of(on, a.cells), off


def _cell(s: dict) -> str:
    return (f"{s['mean']:.2f} ({s['lo']:.2f}–{s['hi']:.2f}); "
            f"{s['with_arrival']}/{s['runs']} runs")


def _steps(s: dict) -> str:
    """ρ(w2, steps) on Table 2's cells, given only when at least
    :data:`.scoring.RHO_MIN_CELLS` of the 23 have an arrival (issue 21), and the median
    steps at w2 = 2.0 → w2 ≥ 2.5."""
    if "rho" not in s:
        return "no arrival"
    rho = (f"{s['rho']:.2f}" if s["rho_cells"] >= RHO_MIN_CELLS and math.isfinite(s["rho"])
           else f"n/a ({s['rho_cells']} of 23 arrive)")
    end = "none arrive" if not math.isfinite(s["steps_25"]) else f"{s['steps_25']:.0f}"
    return f"ρ {rho}; {s['steps_2']:.0f} → {end}"


def table_markdown(assets: Path) -> str:
    """One row per ablation and cell set: mean arrivals a cell (range of the per-seed
    means over seeds 4–8) and runs with an arrival, mechanism on and off; on Table 2
    also ρ(w2, steps) and the median steps at w2 = 2.0 → w2 ≥ 2.5 (paper: −0.97,
    :func:`paper_steps`)."""
    lines = ["| mechanism (model) | switched off | cells | on: mean arrivals a cell "
             "(per-seed range); runs with an arrival | off: the same | on: ρ(w2, steps); "
             "steps at w2 = 2 → ≥ 2.5 | off: the same |", "|---|---|---|---|---|---|---|"]
    for a in ABLATIONS:
        on, off = load(assets, a)
        for label, cells in SETS.items():
            if not set(cells) <= set(a.cells):
                continue
            s_on, s_off = stats(cells_of(on, cells)), stats(cells_of(off, cells))
            t2 = cells == TABLE_2_CELLS
            lines.append(f"| {a.mechanism} ({a.model}) | {a.off} | {label} | "
                         f"{_cell(s_on)} | {_cell(s_off)} | "
                         f"{_steps(s_on) if t2 else '–'} | {_steps(s_off) if t2 else '–'} |")
    return "\n".join(lines) + "\n"


def paper_steps() -> tuple[float, float]:
    """The paper's median Table 2 steps at w2 = 2.0 and at w2 ≥ 2.5."""
    return (float(np.median([r.steps for r in TABLE_2 if r.w2 <= 2.0])),
            float(np.median([r.steps for r in TABLE_2 if r.w2 >= 2.5])))
