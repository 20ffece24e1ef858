"""Table 1 and Table 2 of the paper with our numbers beside them.

The paper lists, within a region of the (w1, w2) plane, every run in which at
least one robot reached the target; a cell of its 0.1 grid that it does not
list had no arrival. Our tables take the same region and list every cell that
has an arrival in the paper *or* in our runs, with both sets of numbers:
the paper's count and steps, our mean count ± sd over seeds, the seeds with an
arrival, and our median steps to the last arrival over those seeds.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import pandas as pd

from .paper import TABLE_1, TABLE_1_W2, TABLE_2, TABLE_2_MIN_W2, W1, W2, PaperRow

MAX_ROWS = 200
"""Longer tables are cut (the cut is stated under the table)."""

COLUMNS = ["w1", "w2", "paper_arrived", "paper_steps", "arrived_mean", "arrived_sd",
           "seeds_arrived", "seeds", "steps_median"]


def in_table_1(w1: float, w2: float) -> bool:
    return w1 <= 1.0 + 1e-9 and any(abs(w2 - v) < 1e-9 for v in TABLE_1_W2)


def in_table_2(w1: float, w2: float) -> bool:
    return w2 >= TABLE_2_MIN_W2 - 1e-9


TABLES: dict[int, tuple[tuple[PaperRow, ...], Callable[[float, float], bool], str]] = {
    1: (TABLE_1, in_table_1, "w1 ≤ 1 and w2 ∈ {0.1, 0.2, 0.3}"),
    2: (TABLE_2, in_table_2, "w2 ≥ 2"),
}


def _key(w1: float, w2: float) -> tuple[float, float]:
    return round(float(w1), 6), round(float(w2), 6)


def our_cells(df: pd.DataFrame) -> pd.DataFrame:
    """Per (w1, w2) cell: mean and sd of arrivals over seeds, seeds with an arrival,
    seeds run, and the median over those seeds of the last arrival's step."""
    steps = pd.to_numeric(df["last_arrival_step"], errors="coerce")
    g = df.assign(_steps=steps, _any=df["arrived"] > 0).groupby([W1, W2])
    out = pd.DataFrame({
        "arrived_mean": g["arrived"].mean(),
        "arrived_sd": g["arrived"].std(ddof=1).fillna(0.0),
        "seeds_arrived": g["_any"].sum().astype(int),
        "seeds": g["arrived"].size().astype(int),
        "steps_median": g["_steps"].median(),
    }).reset_index()
    return out.rename(columns={W1: "w1", W2: "w2"})


def paper_table(df: pd.DataFrame, number: int) -> pd.DataFrame:
    """Rows of Table ``number`` (1 or 2) with the paper's numbers beside ours.

    ``paper_arrived`` is 0 for a cell of the paper's grid it does not list;
    ``paper_steps`` is NaN there. Our columns are NaN for cells we did not run.
    """
    rows, inside, _ = TABLES[number]
    paper = {_key(r.w1, r.w2): r for r in rows}
    ours = our_cells(df)
    ours = ours[[inside(a, b) for a, b in zip(ours["w1"], ours["w2"])]]
    mine = {_key(a, b): rec for a, b, rec in zip(ours["w1"], ours["w2"],
                                                 ours.to_dict("records"))}
    keys = set(paper) | {k for k, rec in mine.items() if rec["seeds_arrived"] > 0}
    out = []
    for k in sorted(keys, key=lambda k: (k[1], k[0])):
        p = paper.get(k)
        m = mine.get(k, {})
        out.append({"w1": k[0], "w2": k[1],
                    "paper_arrived": p.arrived if p else 0,
                    "paper_steps": p.steps if p else math.nan,
                    **{c: m.get(c, math.nan) for c in COLUMNS[4:]}})
    return pd.DataFrame(out, columns=COLUMNS)


def _num(x, fmt: str = "{:.0f}") -> str:
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else fmt.format(x)


def table_markdown(table: pd.DataFrame, number: int) -> str:
    """Markdown of :func:`paper_table`'s result, with a caption line."""
    _, _, region = TABLES[number]
    lines = [f"**Table {number} analogue** ({region}; cells where the paper or we saw at "
             "least one arrival)", "",
             "| w1 | w2 | paper: arrived | paper: steps | ours: arrived (mean ± sd) | "
             "ours: seeds with arrival | ours: steps (median) |",
             "|---:|---:|---:|---:|---:|---:|---:|"]
    for r in table.head(MAX_ROWS).itertuples(index=False):
        ran = not math.isnan(r.seeds)
        ours = f"{r.arrived_mean:.2f} ± {r.arrived_sd:.2f}" if ran else "not run"
        seeds = f"{int(r.seeds_arrived)}/{int(r.seeds)}" if ran else "–"
        lines.append(f"| {r.w1:g} | {r.w2:g} | {r.paper_arrived} | {_num(r.paper_steps)} | "
                     f"{ours} | {seeds} | {_num(r.steps_median)} |")
    if len(table) > MAX_ROWS:
        lines.append(f"\n({len(table) - MAX_ROWS} further rows cut; all numbers are in the "
                     "results CSV.)")
    run = table.dropna(subset=["seeds"])
    both = run[run["paper_arrived"] > 0]
    if len(both):
        ours_steps = both["steps_median"].median()
        lines += ["", f"On the {len(both)} paper row(s) we ran: paper mean "
                      f"{both['paper_arrived'].mean():.2f} robots, ours "
                      f"{both['arrived_mean'].mean():.2f}; paper median steps "
                      f"{both['paper_steps'].median():.0f}, ours {_num(ours_steps)}."]
    return "\n".join(lines) + "\n"


MODEL_COLUMNS = COLUMNS[4:]
"""Our columns, repeated per model (prefixed ``<model>_``) by :func:`side_by_side`."""


def side_by_side(dfs: dict[str, pd.DataFrame], number: int) -> pd.DataFrame:
    """Table ``number`` with the paper's numbers and each model's (one results table
    per model; columns ``<model>_arrived_mean`` …): the paper's rows and every cell in
    the table's region where any model saw an arrival. A model's columns are NaN for a
    cell it did not run."""
    rows, inside, _ = TABLES[number]
    paper = {_key(r.w1, r.w2): r for r in rows}
    mine: dict[str, dict] = {}
    for model, df in dfs.items():
        ours = our_cells(df)
        ours = ours[[inside(a, b) for a, b in zip(ours["w1"], ours["w2"])]]
        mine[model] = {_key(a, b): rec for a, b, rec in zip(ours["w1"], ours["w2"],
                                                            ours.to_dict("records"))}
    keys = set(paper) | {k for cells in mine.values() for k, rec in cells.items()
                         if rec["seeds_arrived"] > 0}
    out = []
    for k in sorted(keys, key=lambda k: (k[1], k[0])):
        p = paper.get(k)
        row = {"w1": k[0], "w2": k[1], "paper_arrived": p.arrived if p else 0,
               "paper_steps": p.steps if p else math.nan}
        for model, cells in mine.items():
            m = cells.get(k, {})
            row.update({f"{model}_{c}": m.get(c, math.nan) for c in MODEL_COLUMNS})
        out.append(row)
    return pd.DataFrame(out, columns=COLUMNS[:4] + [f"{m}_{c}" for m in dfs
                                                      for c in MODEL_COLUMNS])


def side_by_side_markdown(table: pd.DataFrame, number: int, models: list[str]) -> str:
    """Markdown of :func:`side_by_side`'s result: per model, arrivals mean ± sd, seeds
    with an arrival, median steps."""
    _, _, region = TABLES[number]
    head = "| w1 | w2 | paper: arrived | paper: steps | " + " | ".join(
        f"{m}: arrived (mean ± sd) | {m}: seeds with arrival | {m}: steps (median)"
        for m in models) + " |"
    lines = [f"**Table {number}, paper and contact models side by side** ({region}; cells "
             "where the paper or a model saw at least one arrival)", "", head,
             "|---:|---:|---:|---:|" + "---:|---:|---:|" * len(models)]
    for r in table.head(MAX_ROWS).to_dict("records"):
        cells = [f"{r['w1']:g}", f"{r['w2']:g}", str(r["paper_arrived"]),
                 _num(r["paper_steps"])]
        for m in models:
            if math.isnan(r[f"{m}_seeds"]):
                cells += ["not run", "–", "–"]
            else:
                cells += [f"{r[f'{m}_arrived_mean']:.2f} ± {r[f'{m}_arrived_sd']:.2f}",
                          f"{int(r[f'{m}_seeds_arrived'])}/{int(r[f'{m}_seeds'])}",
                          _num(r[f"{m}_steps_median"])]
        lines.append("| " + " | ".join(cells) + " |")
    if len(table) > MAX_ROWS:
        lines.append(f"\n({len(table) - MAX_ROWS} further rows cut; all numbers are in the "
                     "results CSVs.)")
    listed = table[table["paper_arrived"] > 0]
    for m in models:
        ran = listed.dropna(subset=[f"{m}_seeds"])
        if len(ran):
            lines += ["", f"{m}, on the {len(ran)} paper row(s) run: mean "
                          f"{ran[f'{m}_arrived_mean'].mean():.2f} robots (paper "
                          f"{ran['paper_arrived'].mean():.2f}), mean |ours − paper| "
                          f"{(ran[f'{m}_arrived_mean'] - ran['paper_arrived']).abs().mean():.2f};"
                          f" median steps {_num(ran[f'{m}_steps_median'].median())} (paper "
                          f"{ran['paper_steps'].median():.0f})."]
    return "\n".join(lines) + "\n"
