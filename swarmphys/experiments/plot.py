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


def _edges(values: np.ndarray) -> np.ndarray:
    """Cell edges halfway between sorted centres (a single centre gets a unit cell)."""
    if len(values) == 1:
        return np.array([values[0] - 0.5, values[0] + 0.5])
    mid = (values[1:] + values[:-1]) / 2
    return np.concatenate([[2 * values[0] - mid[0]], mid, [2 * values[-1] - mid[-1]]])


def plot_heatmap(df, x: str, y: str, value: str, ax=None):
    """The mean over seeds of ``value`` per (``x``, ``y``) cell, as a ``QuadMesh`` of shape
    (number of y values, number of x values); empty cells are blank. Failed runs are
    left out. Returns the Figure."""
    x, y, value = (resolve_column(df, c) for c in (x, y, value))
    _distinct(x=x, y=y, value=value)
    _metric(df, "value", value)
    for c in (x, y, value):
        _numeric_column(df, c)
    df = ok_rows(df)
    table = df.pivot_table(index=y, columns=x, values=value, aggfunc="mean", dropna=False)
    table = table.sort_index().sort_index(axis=1)
    fig, ax = _axes(ax)
    xs = table.columns.to_numpy(dtype=float)
    ys = table.index.to_numpy(dtype=float)
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(table.to_numpy(float)),
                         shading="flat", cmap="viridis")
    runs = int(df.groupby([x, y]).size().max())
    fig.colorbar(mesh, ax=ax, label=f"{label(value)} (mean over {runs} runs)" if runs > 1
                 else f"{label(value)} (one run per cell)")
    ax.set_xlabel(label(x))
    ax.set_ylabel(label(y))
    return fig


def save(fig, path: str, what: str | None = None) -> None:
    """Write a figure; the format follows the extension (.png, .svg, .pdf)."""
    output.write_file(path, lambda tmp: fig.savefig(tmp, dpi=150), what)
