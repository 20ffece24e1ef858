"""Figures of sweep results (matplotlib, no pyplot: no global state, no display needed).

:func:`plot_lines`: a metric against one parameter, a line per value of another
(the paper's figures), mean over seeds with a band for the spread.
:func:`plot_heatmap`: a metric over two parameters, the mean over seeds per cell.
"""

from __future__ import annotations

import numpy as np

from ..errors import UsageError
from ..output import files as output
from .results import label, ok_rows, param_columns, resolve_column

SPREADS = ("std", "minmax", "none")


def _axes(ax):
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise UsageError("plots need matplotlib: pip install 'swarmphys[plot]'") from None
    if ax is not None:
        return ax.figure, ax
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    return fig, fig.add_subplot()


def _distinct(**columns: str) -> None:
    """Refuse one column in two roles (``--x w1 --y w1``)."""
    seen: dict[str, str] = {}
    for role, column in columns.items():
        if column in seen:
            raise UsageError(f"--{seen[column]} and --{role} are both {column}: "
                             "they must be different columns")
        seen[column] = role


def _metric(df, role: str, column: str) -> None:
    if column in param_columns(df) or column == "seed":
        raise UsageError(f"--{role} {column}: is a swept parameter, expected a metric")


def _numeric_column(df, column: str) -> None:
    import pandas as pd

    if not pd.api.types.is_numeric_dtype(df[column]):
        raise UsageError(f"{column!r} is not numeric, it cannot be plotted")


def plot_lines(df, x: str, y: str, series: tuple[str, list] | None = None, ax=None, *,
               spread: str = "std"):
    """``y`` (a metric) against ``x`` (a parameter), one line per value of ``series``.

    series: ``(key, values)``; ``values`` None or empty for every value present.
    spread: band around the mean over seeds: ``std`` (± one standard
        deviation), ``minmax`` (lowest to highest) or ``none``.
    Runs with other parameters varying are pooled into the same mean; failed runs
    are left out. Returns the matplotlib Figure; one ``Line2D`` per series on its axes.
    """
    if spread not in SPREADS:
        raise UsageError(f"spread {spread!r}: expected one of {', '.join(SPREADS)}")
    x, y = resolve_column(df, x), resolve_column(df, y)
    key = None if series is None else resolve_column(df, series[0])
    _distinct(x=x, y=y, **({} if key is None else {"series": key}))
    _metric(df, "y", y)
    _numeric_column(df, y)
    df = ok_rows(df)
    groups = [(None, df)]
    if series is not None:
        values = series[1]
        present = sorted(df[key].dropna().unique().tolist())
        values = list(values) if values else present
        groups = []
        for v in values:
            sub = df[df[key] == v]
            if sub.empty:
                raise UsageError(f"no rows with {key} = {v}; values present: "
                                 f"{', '.join(map(str, present))}")
            groups.append((v, sub))
    fig, ax = _axes(ax)
    seeds = int(df.groupby([c for c in (x, key) if c]).size().max())
    for value, sub in groups:
        stats = sub.groupby(x)[y].agg(["mean", "std", "min", "max"]).sort_index()
        xs = stats.index.to_numpy()
        line, = ax.plot(xs, stats["mean"], marker="o" if len(xs) <= 25 else None,
                        markersize=4, label=None if key is None else f"{value:g}"
                        if isinstance(value, float) else str(value))
        if spread == "std":
            sd = stats["std"].fillna(0.0)
            lo, hi = stats["mean"] - sd, stats["mean"] + sd
        elif spread == "minmax":
            lo, hi = stats["min"], stats["max"]
        if spread != "none" and seeds > 1:
            ax.fill_between(xs, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel(label(x))
    band = {"std": " ± std", "minmax": ", min–max", "none": ""}[spread]
    ax.set_ylabel(label(y))
    ax.set_title(f"{label(y)}: mean{band if seeds > 1 else ''} over {seeds} "
                 f"run{'s' if seeds > 1 else ''} per point", fontsize="medium")
    if key is not None:
        ax.legend(title=label(key), fontsize="small")
    ax.grid(True, alpha=0.3)
    return fig


def plot_heatmap(df, x: str, y: str, value: str, ax=None):
    """The mean over seeds of ``value`` per (``x``, ``y``) cell, as a ``QuadMesh`` of shape
    (number of y values, number of x values). Each axis has one evenly drawn cell per
    value it takes, labelled with the value (as ``reproduce``'s heatmaps: a grid such as
    0.1, 0.2, 0.3, 1, 2 is not squeezed into its first cells). Cells with no value (no
    run, or the metric missing in each run: no arrival) are hatched grey, with a key.
    Failed runs are left out. Returns the Figure."""
    x, y, value = (resolve_column(df, c) for c in (x, y, value))
    _distinct(x=x, y=y, value=value)
    _metric(df, "value", value)
    for c in (x, y, value):
        _numeric_column(df, c)
    df = ok_rows(df)
    table = df.pivot_table(index=y, columns=x, values=value, aggfunc="mean", dropna=False)
    xs = sorted(df[x].dropna().unique())
    ys = sorted(df[y].dropna().unique())
    table = table.reindex(index=ys, columns=xs)
    fig, ax = _axes(ax)
    cells = np.ma.masked_invalid(table.to_numpy(float))
    mesh = ax.pcolormesh(np.arange(len(xs) + 1), np.arange(len(ys) + 1), cells,
                         shading="flat", cmap="viridis")
    runs = int(df.groupby([x, y]).size().max())
    fig.colorbar(mesh, ax=ax, label=f"{label(value)} (mean over {runs} runs)" if runs > 1
                 else f"{label(value)} (one run per cell)")
    _value_ticks(ax.xaxis, xs)
    _value_ticks(ax.yaxis, ys)
    if np.ma.count_masked(cells):
        from matplotlib.patches import Patch

        ax.set_facecolor(EMPTY_CELL)
        ax.patch.set_hatch("//")
        ax.patch.set_edgecolor("white")
        ax.legend(handles=[Patch(facecolor=EMPTY_CELL, edgecolor="white", hatch="//",
                                 label="no value: no run, or no run with a value")],
                  loc="upper left", bbox_to_anchor=(0.0, -0.12), fontsize=8, frameon=False)
    ax.set_xlabel(label(x))
    ax.set_ylabel(label(y))
    return fig


EMPTY_CELL = "#d0d0d0"
"""The grey under a heatmap's cells without a value."""


def _value_ticks(axis, values, most: int = 20) -> None:
    """A tick at the centre of each value's cell, labelled with the value; at most
    ``most`` of them (every k-th for a long axis)."""
    every = max(1, int(np.ceil(len(values) / most)))
    idx = np.arange(0, len(values), every)
    axis.set_ticks(idx + 0.5)
    axis.set_ticklabels([f"{values[i]:g}" for i in idx], fontsize=8)


def save(fig, path: str, what: str | None = None) -> None:
    """Write a figure; the format follows the extension (.png, .svg, .pdf)."""
    output.write_file(path, lambda tmp: fig.savefig(tmp, dpi=150), what)
