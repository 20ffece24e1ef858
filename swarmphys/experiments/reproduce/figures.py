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
from .paper import FIGURES, W1, W2, FigureSpec, known_cells, listed_cells

LABELS = {W1: "w1 (collision avoidance weight)", W2: "w2 (goal weight)",
          "arrived": "robots reaching the target",
          "last_arrival_step": "steps to reach the goal (last arrival)",
          "robot_robot_episodes": "robot–robot collision episodes",
          "robot_obstacle_episodes": "robot–obstacle collision episodes"}
SHORT = {W1: "w1", W2: "w2"}


def _per_seed(df: pd.DataFrame, x: str, y: str, series: str, value: float) -> pd.DataFrame:
    sub = df[np.isclose(df[series], value)]
    return sub.assign(_y=pd.to_numeric(sub[y], errors="coerce"))


def paper_points(spec: FigureSpec, value: float, lo: float, hi: float
                 ) -> tuple[list[float], list[float]]:
    """The paper's own values on the curve ``spec.series = value`` with x in
    [lo, hi]: its listed rows and, for arrivals, the zeros its tables imply
    (:func:`.paper.known_cells`); steps exist only for listed rows."""
    pts = []
    for c in known_cells().values():
        x, s = (c.w1, c.w2) if spec.x == W1 else (c.w2, c.w1)
        if abs(s - value) > 1e-9 or not lo - 1e-9 <= x <= hi + 1e-9:
            continue
        if spec.y == "arrived":
            pts.append((x, float(c.arrived)))
        elif c.steps is not None:
            pts.append((x, float(c.steps)))
    pts.sort()
    return [p[0] for p in pts], [p[1] for p in pts]


def paper_figure(df: pd.DataFrame, spec: FigureSpec, paper: bool = True) -> Figure:
    """One of Figures 6–9: ``spec.y`` against ``spec.x``, one curve per ``spec.series``
    value present in ``df``; mean over seeds with a min–max band. ``paper``: the
    paper's own points on each curve (:func:`paper_points`) as crosses of the
    curve's colour, one legend entry "paper, …" per curve that has any."""
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    xs = pd.to_numeric(df[spec.x], errors="coerce")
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
        if paper:
            px, py = paper_points(spec, value, float(xs.min()), float(xs.max()))
            if px:
                ax.plot(px, py, "x", ms=5, mew=1.2, color=line.get_color(), linestyle="none",
                        label=f"paper, {SHORT[spec.series]} = {value:g}")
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
            title: str | None = None, paper: bool = False) -> Figure:
    """``value`` aggregated over seeds (``mean`` or ``median``) on the (w1, w2) grid,
    one cell per grid point (the grid may be uneven: cells are evenly drawn and
    labelled with their weights). Empty cells (no value) are left blank.
    ``paper``: the paper's arrival region outlined, a red square round each grid
    cell its tables list (:func:`outline_paper`)."""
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
    if paper and outline_paper(ax, w1s, w2s):
        ax.set_title(ax.get_title() + "\nred: the paper's cells with an arrival (Tables 1–2)",
                     fontsize=10)
    return fig


def outline_paper(ax, w1s, w2s) -> int:
    """Outline, on a heatmap drawn with one unit cell per grid value, every cell
    that the paper's tables list (an arrival in the paper); returns how many."""
    from matplotlib.patches import Rectangle

    col = {round(float(v), 6): i for i, v in enumerate(w1s)}
    row = {round(float(v), 6): j for j, v in enumerate(w2s)}
    n = 0
    for c in listed_cells():
        i, j = col.get(round(c.w1, 6)), row.get(round(c.w2, 6))
        if i is None or j is None:
            continue
        ax.add_patch(Rectangle((i, j), 1, 1, fill=False, edgecolor="red", linewidth=1.0))
        n += 1
    return n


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
    out["heatmap_arrived"] = heatmap(df, "arrived", paper=True)
    out["heatmap_steps"] = heatmap(df, "last_arrival_step", agg="median", paper=True)
    out["collisions"] = collisions_figure(df)
    return out


def save(fig: Figure, path: str | os.PathLike) -> None:
    output.write_file(path, lambda tmp: fig.savefig(tmp, dpi=110))


def paths_figure(runs: dict[str, object], title: str = "") -> Figure:
    """Side by side, one panel per run (label → a :class:`~swarmphys.core.records.trajectory.
    Trajectory`): each robot's path, where it ended (green dot: reached the target,
    red cross: crashed, grey square: still driving or stalled), the collision events
    (orange dots), the circle obstacles and the target. Shows *how* two contact
    models' runs of one cell differ, which the counts alone do not."""
    from matplotlib.patches import Circle

    from ...core.swarm.status import Status

    fig = Figure(figsize=(5.2 * len(runs), 4.2), layout="constrained")
    axes = fig.subplots(1, len(runs), squeeze=False)[0]
    for ax, (label, tr) in zip(axes, runs.items()):
        sc = tr.scenario
        for ob in sc.obstacles:
            if getattr(ob, "type", "") == "circle":
                ax.add_patch(Circle(ob.center, ob.radius, color="0.55", zorder=1))
        ax.add_patch(Circle(sc.target.center, sc.target.radius, fill=False, ls="--",
                            color="green", zorder=1))
        pos, status = tr.positions, tr.status
        ends = {"arrived": 0, "crashed": 0, "left": 0}
        for i in range(pos.shape[1]):
            ok = ~np.isnan(pos[:, i, 0])
            ax.plot(pos[ok, i, 0], pos[ok, i, 1], lw=0.8, zorder=2)
            last = np.flatnonzero(ok)[-1]
            x, y = pos[last, i]
            final = int(status[-1, i])
            if final == Status.ARRIVED:
                ax.plot(x, y, "o", color="green", ms=5, zorder=4)
                ends["arrived"] += 1
            elif final == Status.CRASHED:
                ax.plot(x, y, "x", color="red", ms=7, mew=2, zorder=4)
                ends["crashed"] += 1
            else:
                ax.plot(x, y, "s", color="0.3", ms=4, zorder=4)
                ends["left"] += 1
        if len(tr.collisions):
            ax.plot(tr.collisions[:, 2], tr.collisions[:, 3], ".", color="orange", ms=4,
                    zorder=3)
        ax.set_aspect("equal")
        ax.set_xlim(0, sc.arena.size[0])
        ax.set_ylim(0, sc.arena.size[1])
        ax.set_title(f"{label}: {ends['arrived']} arrived, {ends['crashed']} crashed, "
                     f"{ends['left']} left; {tr.steps} steps, {len(tr.collisions)} "
                     "collision events", fontsize=8)
        ax.set_xlabel("x, m")
        ax.set_ylabel("y, m")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
