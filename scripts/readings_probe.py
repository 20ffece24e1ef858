"""Summarise the readings probe (scripts/readings_probe.sh) into the table of
docs/guide/reproduction.md, "Readings tried": one row per reading.

    python scripts/readings_probe.py [docs/assets/reproduction/readings]

Reads every ``<reading>.csv`` there (a ``swarmphys sweep`` results file over the
probe's 10 × 10 grid), prints the markdown table and writes it as ``summary.csv``
beside them. The paper's numbers are those of its Tables 1 and 2 on the grid's cells.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path
from statistics import mean, median

from scipy.stats import spearmanr

from swarmphys.experiments.reproduce.paper import paper_cell

W1 = "behaviors.avoid_collision.weight"
W2 = "behaviors.move_to_goal.weight"
ORDER = ["default", "falloff_inverse_square", "falloff_linear", "rays_sum", "side_obstacles",
         "clip_avoid_collision", "clip_move_to_goal", "over_unarrived", "over_all",
         "on_crash_continue"]


def known(w1: float, w2: float) -> bool:
    """The paper says what happens here (its known region: w1 ≤ 1 or w2 ≥ 2)."""
    return paper_cell(w1, w2) is not None


def listed(table: str) -> dict[tuple[float, float], tuple[int, int]]:
    """The grid's cells that ``table`` ("table 1", "table 2") lists: (arrived, steps)."""
    return {c: (k.arrived, k.steps) for c in CELLS
            if (k := paper_cell(*c)) is not None and k.source == table}


CELLS = [(w1, w2) for w1 in (0.1, 0.3, 0.6, 0.8, 1.0, 2.5, 6.0, 7.8, 9.5, 10.0)
         for w2 in (0.1, 0.2, 0.3, 0.6, 1.0, 1.5, 2.0, 2.2, 2.6, 3.2)]
"""The probe's grid (scripts/readings_probe.sh)."""
MIN_RHO_CELLS = 18
"""ρ(w2, steps) is given only when at least this many of Table 2's 23 listed cells have
an arrival (issue 21)."""


def _cells(path: Path) -> dict[tuple[float, float], list[dict]]:
    cells: dict[tuple[float, float], list[dict]] = {}
    for r in csv.DictReader(path.open()):
        if r["status"] == "ok":
            cells.setdefault((round(float(r[W1]), 3), round(float(r[W2]), 3)), []).append(r)
    return cells


def _arrival_cells(cells, seeds, keep=lambda c: True) -> list[int]:
    """Per seed, the cells (of those ``keep`` keeps) where some robot arrived."""
    return [sum(1 for c, rs in cells.items() if keep(c) for r in rs
                if int(r["seed"]) == s and int(r["arrived"]) > 0) for s in seeds]


def summarise(path: Path) -> dict:
    """One reading's row: the 10 × 10 grid's numbers, and Table 2's block's when its
    results file (``table2/<reading>.csv``) exists."""
    cells = _cells(path)
    runs = [r for rs in cells.values() for r in rs]
    seeds = sorted({int(r["seed"]) for r in runs})
    t1 = listed("table 1")
    on1 = [c for c in cells if c in t1]
    low = [r for c, rs in cells.items() if c[0] < 0.3 for r in rs]
    row = {
        "reading": path.stem, "seeds": f"{seeds[0]}-{seeds[-1]}", "runs": len(runs),
        "arrival_cells_per_seed": _arrival_cells(cells, seeds),
        "known_region_arrival_cells_per_seed": _arrival_cells(cells, seeds,
                                                              lambda c: known(*c)),
        "band_arrival_cells_per_seed": _arrival_cells(
            cells, seeds, lambda c: c[0] >= 6 and 2.0 <= c[1] <= 3.5),
        "table1_mean_arrivals": round(mean(int(r["arrived"]) for c in on1
                                           for r in cells[c]), 2),
        "runs_with_arrivals_w1_below_0.3": f"{sum(int(r['arrived']) > 0 for r in low)}"
                                           f"/{len(low)}",
    }
    block = path.parent / "table2" / path.name
    if block.exists():
        b = _cells(block)
        t2 = {(k.w1, k.w2): k for k in map(lambda c: paper_cell(*c), b) if k and k.steps}
        row["table2_block_arrival_cells_per_seed"] = _arrival_cells(b, seeds)
        row["table2_block_mean_arrivals_listed"] = round(mean(
            int(r["arrived"]) for c in t2 for r in b[c]), 2)
        w2s, steps, errors, firsts = [], [], [], []
        for c, k in sorted(t2.items()):
            got = [int(r["last_arrival_step"]) for r in b[c] if int(r["arrived"]) > 0]
            if got:
                w2s.append(c[1])
                steps.append(median(got))
                errors.append(abs(median(got) - k.steps) / k.steps)
                firsts.append(median(int(r["first_arrival_step"]) for r in b[c]
                                     if int(r["arrived"]) > 0))
        row["table2_listed_cells_with_arrivals"] = f"{len(steps)}/{len(t2)}"
        for col, key in (("last_arrival_step", "block_median_steps_by_w2"),
                         ("first_arrival_step", "block_median_first_arrival_by_w2")):
            by_w2: dict[float, list[int]] = {}
            for c, rs in b.items():
                for r in rs:
                    if int(r["arrived"]) > 0:
                        by_w2.setdefault(c[1], []).append(int(r[col]))
            row[key] = " ".join(f"{w:g}:{median(v):g}" for w, v in sorted(by_w2.items()))
        row["rho_w2_steps"] = round(float(spearmanr(w2s, steps)[0]), 2) \
            if len(steps) >= MIN_RHO_CELLS else None
        row["rho_w2_first_arrival"] = round(float(spearmanr(w2s, firsts)[0]), 2) \
            if len(steps) >= MIN_RHO_CELLS else None
        row["median_steps_error"] = round(median(errors), 3) if errors else None
        row["median_steps_table2"] = median(steps) if steps else None
    return row


def paper_row() -> dict:
    t1, t2 = listed("table 1"), [k for k in _all_listed() if k.source == "table 2"]
    return {"arrival_cells": len(t1) + sum(1 for c in CELLS if c in listed("table 2")),
            "known_cells": sum(1 for c in CELLS if known(*c)),
            "band_cells": sum(1 for c in CELLS if c in listed("table 2")),
            "table1": round(mean(a for a, _ in t1.values()), 2),
            "table2_mean": round(mean(k.arrived for k in t2), 2),
            "rho": round(float(spearmanr([k.w2 for k in t2], [k.steps for k in t2])[0]), 2),
            "table2_median_steps": median(k.steps for k in t2)}


def _all_listed():
    from swarmphys.experiments.reproduce.paper import listed_cells

    return listed_cells()


def _fmt(v) -> str:
    if isinstance(v, list):
        return " / ".join(map(str, v))
    return "–" if v is None else str(v)


def main(folder: str = "docs/assets/reproduction/readings") -> None:
    base = Path(folder)
    found = {p.stem: p for p in base.glob("*.csv") if p.stem != "summary"}
    out = [summarise(found[n]) for n in ORDER if n in found]
    if not out:
        sys.exit(f"no results files in {base}")
    keys = list(dict.fromkeys(k for row in out for k in row))
    with (base / "summary.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, keys)
        w.writeheader()
        for row in out:
            w.writerow({k: _fmt(row.get(k)) for k in keys})
    p = paper_row()
    print("| reading | arrival cells per seed, grid (known region) | band | Table 1 mean | "
          "runs with arrivals at w1 < 0.3 | Table 2 block: arrival cells per seed | "
          "listed cells reached | mean arrivals, listed | median steps | ρ(w2, steps) | "
          "steps error |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    print(f"| paper | {p['arrival_cells']} ({p['arrival_cells']} of {p['known_cells']}) | "
          f"{p['band_cells']} | {p['table1']} | 0 | 23 | 23/23 | {p['table2_mean']} | "
          f"{p['table2_median_steps']:g} | {p['rho']} | – |")
    for r in out:
        print(f"| {r['reading']} | {_fmt(r['arrival_cells_per_seed'])} "
              f"({_fmt(r['known_region_arrival_cells_per_seed'])}) | "
              f"{_fmt(r['band_arrival_cells_per_seed'])} | {r['table1_mean_arrivals']} | "
              f"{r['runs_with_arrivals_w1_below_0.3']} | "
              f"{_fmt(r.get('table2_block_arrival_cells_per_seed'))} | "
              f"{_fmt(r.get('table2_listed_cells_with_arrivals'))} | "
              f"{_fmt(r.get('table2_block_mean_arrivals_listed'))} | "
              f"{_fmt(r.get('median_steps_table2'))} | {_fmt(r.get('rho_w2_steps'))} | "
              f"{_fmt(r.get('median_steps_error'))} |")
    print("\n| reading | last arrival, median by w2 | first arrival, median by w2 | "
          "ρ(w2, first arrival), listed cells |")
    print("|---|---|---|---|")
    for r in out:
        print(f"| {r['reading']} | {_fmt(r.get('block_median_steps_by_w2'))} | "
              f"{_fmt(r.get('block_median_first_arrival_by_w2'))} | "
              f"{_fmt(r.get('rho_w2_first_arrival'))} |")


if __name__ == "__main__":
    main(*sys.argv[1:])
