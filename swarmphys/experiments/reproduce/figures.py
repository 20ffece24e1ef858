"""Figures 6–9 of the paper redrawn from our runs, heatmaps over (w1, w2), and
the physically counted collisions the paper could only describe.

Every curve is the mean over seeds; the band around it spans the seeds'
minimum to maximum. Functions return a matplotlib ``Figure`` (no pyplot
state), which :func:`save` writes.
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ...output import files as output
from .paper import FIGURES, W1, W2, FigureSpec

LABELS = {W1: "w1 (collision avoidance weight)", W2: "w2 (goal weight)",
          "arrived": "robots reaching the target",
          "last_arrival_step": "steps to reach the goal (last arrival)",
          "robot_robot_episodes": "robot–robot collision episodes",
          "robot_obstacle_episodes": "robot–obstacle collision episodes"}
SHORT = {W1: "w1", W2: "w2"}


def _per_seed(df: pd.DataFrame, x: str, y: str, series: str, value: float) -> pd.DataFrame:
    sub = df[np.isclose(df[series], value)]
    return sub.assign(_y=pd.to_numeric(sub[y], errors="coerce"))


def paper_figure(df: pd.DataFrame, spec: FigureSpec) -> Figure:
    """One of Figures 6–9: ``spec.y`` against ``spec.x``, one curve per ``spec.series``
    value present in ``df``; mean over seeds with a min–max band."""
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    for value in spec.values:
        sub = _per_seed(df, spec.x, spec.y, spec.series, value)
        if sub.empty:
            continue
        g = sub.groupby(spec.x)["_y"]
        mean, lo, hi = g.mean(), g.min(), g.max()
        (line,) = ax.plot(mean.index, mean.values, marker="o", ms=3,
                          label=f"{SHORT[spec.series]} = {value:g}")
        ax.fill_between(lo.index, lo.values, hi.values, color=line.get_color(), alpha=0.15,
                        linewidth=0)
    ax.set_xlabel(LABELS[spec.x])
    ax.set_ylabel(LABELS[spec.y])
    ax.set_title(f"Figure {spec.number} analogue: {spec.title}", fontsize=10)
    if spec.y == "arrived":
        ax.set_ylim(-0.2, None)
    if ax.lines:
        ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def heatmap(df: pd.DataFrame, value: str, *, agg: str = "mean", ax=None,
            title: str | None = None) -> Figure:
    """``value`` aggregated over seeds (``mean`` or ``median``) on the (w1, w2) grid,
    one cell per grid point (the grid may be uneven: cells are evenly drawn and
    labelled with their weights). Empty cells (no value) are left blank."""
    v = pd.to_numeric(df[value], errors="coerce")
    grid = df.assign(_v=v).pivot_table(index=W2, columns=W1, values="_v", aggfunc=agg,
                                       dropna=False)
    w1s = sorted(df[W1].unique())
    w2s = sorted(df[W2].unique())
    grid = grid.reindex(index=w2s, columns=w1s)
    if ax is None:
        fig = Figure(figsize=(7.0, 5.0), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    mesh = ax.pcolormesh(np.arange(len(w1s) + 1), np.arange(len(w2s) + 1),
                         np.ma.masked_invalid(grid.to_numpy(float)), cmap="viridis")
    fig.colorbar(mesh, ax=ax, label=f"{LABELS.get(value, value)} ({agg} over seeds)")
    _ticks(ax, w1s, w2s)
    ax.set_xlabel(LABELS[W1])
    ax.set_ylabel(LABELS[W2])
    ax.set_title(title or f"{LABELS.get(value, value)} over (w1, w2)", fontsize=10)
    return fig


def _ticks(ax, w1s, w2s, most: int = 20) -> None:
    for axis, vals in ((ax.xaxis, w1s), (ax.yaxis, w2s)):
        every = max(1, int(np.ceil(len(vals) / most)))
        idx = np.arange(0, len(vals), every)
        axis.set_ticks(idx + 0.5)
        axis.set_ticklabels([f"{vals[i]:g}" for i in idx], fontsize=7)


def collisions_figure(df: pd.DataFrame) -> Figure:
    """Robot–robot and robot–obstacle collision episodes per run over (w1, w2)."""
    fig = Figure(figsize=(13.0, 5.0), layout="constrained")
    a, b = fig.subplots(1, 2)
    heatmap(df, "robot_robot_episodes", ax=a, title="robot–robot collision episodes per run")
    heatmap(df, "robot_obstacle_episodes", ax=b,
            title="robot–obstacle collision episodes per run")
    return fig


def all_figures(df: pd.DataFrame) -> dict[str, Figure]:
    """File stem → figure, for everything ``reproduce`` draws."""
    out = {f"figure{spec.number}": paper_figure(df, spec) for spec in FIGURES}
    out["heatmap_arrived"] = heatmap(df, "arrived")
    out["heatmap_steps"] = heatmap(df, "last_arrival_step", agg="median")
    out["collisions"] = collisions_figure(df)
    return out


def save(fig: Figure, path: str | os.PathLike) -> None:
    output.write_file(path, lambda tmp: fig.savefig(tmp, dpi=110))
