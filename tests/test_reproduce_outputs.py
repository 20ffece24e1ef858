"""Table and figure writers of ``reproduce`` on a small synthetic results table."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import QuadMesh

from swarmphys.experiments.reproduce import figures, tables
from swarmphys.experiments.reproduce.paper import FIGURES, TABLE_1, TABLE_2, W1, W2


def results(rows) -> pd.DataFrame:
    """rows: (w1, w2, seed, arrived, last_arrival_step or None, rr episodes, ro episodes)."""
    return pd.DataFrame([{W1: a, W2: b, "seed": s, "arrived": n, "last_arrival_step": st,
                          "robot_robot_episodes": rr, "robot_obstacle_episodes": ro}
                         for a, b, s, n, st, rr, ro in rows])


SMALL = results([
    (0.3, 0.1, 1, 4, 7000, 0, 1), (0.3, 0.1, 2, 2, 7100, 0, 3),   # a paper row
    (0.2, 0.1, 1, 1, 8000, 0, 0), (0.2, 0.1, 2, 0, None, 0, 0),   # ours only
    (0.5, 0.2, 1, 0, None, 0, 0), (0.5, 0.2, 2, 0, None, 0, 0),   # nobody: not listed
    (9.5, 2.0, 1, 3, 230, 2, 0), (9.5, 2.0, 2, 1, 250, 4, 0),     # a Table 2 row
    (1.0, 3.0, 1, 1, 150, 1, 1), (1.0, 3.0, 2, 0, None, 1, 1),    # ours only, Table 2
])


def test_table_1_rows_and_numbers():
    t = tables.paper_table(SMALL, 1)
    assert len(t) == len(TABLE_1) + 1
    row = t[(t.w1 == 0.3) & (t.w2 == 0.1)].iloc[0]
    assert (row.paper_arrived, row.paper_steps) == (4, 7049)
    assert row.arrived_mean == 3.0 and row.arrived_sd == pytest.approx(math.sqrt(2))
    assert (row.seeds_arrived, row.seeds, row.steps_median) == (2, 2, 7050)
    extra = t[(t.w1 == 0.2) & (t.w2 == 0.1)].iloc[0]
    assert extra.paper_arrived == 0 and math.isnan(extra.paper_steps)
    assert (extra.arrived_mean, extra.seeds_arrived, extra.steps_median) == (0.5, 1, 8000)
    assert not ((t.w1 == 0.5) & (t.w2 == 0.2)).any() or \
        t[(t.w1 == 0.5) & (t.w2 == 0.2)].paper_arrived.iloc[0] == 0
    not_run = t[(t.w1 == 0.4) & (t.w2 == 0.1)].iloc[0]
    assert not_run.paper_arrived == 3 and math.isnan(not_run.seeds)
    assert list(t.w2) == sorted(t.w2)


def test_table_markdown_lines():
    md = tables.table_markdown(tables.paper_table(SMALL, 1), 1)
    assert "| 0.3 | 0.1 | 4 | 7049 | 3.00 ± 1.41 | 2/2 | 7050 |" in md
    assert "| 0.2 | 0.1 | 0 | – | 0.50 ± 0.71 | 1/2 | 8000 |" in md
    assert "| 0.4 | 0.1 | 3 | 7108 | not run | – | – |" in md
    assert md.count("\n| ") == len(TABLE_1) + 1 + 1  # rows + header
    t2 = tables.paper_table(SMALL, 2)
    assert len(t2) == len(TABLE_2) + 1
    md2 = tables.table_markdown(t2, 2)
    assert "| 9.5 | 2 | 2 | 222 | 2.00 ± 1.41 | 2/2 | 240 |" in md2
    assert "| 1 | 3 | 0 | – | 0.50 ± 0.71 | 1/2 | 150 |" in md2
    assert "On the 1 paper row(s) we ran: paper mean 2.00 robots, ours 2.00" in md2


def grid_results() -> pd.DataFrame:
    rows = []
    for a in (0.1, 4.0, 6.0, 8.0, 10.0):
        for b in (0.1, 0.2, 1.0, 1.5, 2.0):
            for s in (1, 2):
                n = int(a) % 3 + s
                rows.append((a, b, s, n, 100 * s + a if n else None, int(a * b), s))
    rows[0] = (0.1, 0.1, 1, 0, None, 0, 1)
    rows[1] = (0.1, 0.1, 2, 0, None, 0, 1)
    return results(rows)


def test_paper_figures_draw_one_mean_line_per_series():
    df = grid_results()
    for spec in FIGURES:
        fig = figures.paper_figure(df, spec)
        ax = fig.axes[0]
        assert len(ax.lines) == 4
        assert [t.get_text() for t in ax.get_legend().get_texts()] == \
            [f"{'w1' if spec.series == W1 else 'w2'} = {v:g}" for v in spec.values]
        assert len(ax.collections) == 4  # min-max bands
    fig6 = figures.paper_figure(df, FIGURES[0])
    x, y = fig6.axes[0].lines[0].get_data()          # w1 = 4: arrived = 4 % 3 + seed
    assert list(x) == [0.1, 0.2, 1.0, 1.5, 2.0]
    assert np.allclose(y, 2.5)
    fig9 = figures.paper_figure(df, FIGURES[3])
    x, y = fig9.axes[0].lines[0].get_data()          # w2 = 0.1: steps 100 s + w1
    assert list(x) == [0.1, 4.0, 6.0, 8.0, 10.0]
    assert np.isnan(y[0]) and np.allclose(y[1:], [154, 156, 158, 160])


def test_heatmaps_have_one_cell_per_grid_point():
    df = grid_results()
    fig = figures.heatmap(df, "arrived")
    mesh = next(c for c in fig.axes[0].collections if isinstance(c, QuadMesh))
    data = mesh.get_array()
    assert data.size == 25
    assert data.reshape(5, 5)[0, 0] == 0.0          # (w1, w2) = (0.1, 0.1)
    assert data.reshape(5, 5)[2, 1] == pytest.approx(2.5)  # w2 = 1, w1 = 4
    steps = figures.heatmap(df, "last_arrival_step", agg="median")
    m = next(c for c in steps.axes[0].collections if isinstance(c, QuadMesh)).get_array()
    assert np.ma.is_masked(m) and m.mask.reshape(5, 5)[0, 0] and m.mask.sum() == 1
    coll = figures.collisions_figure(df)
    meshes = [c for ax in coll.axes[:2] for c in ax.collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 2 and len(coll.axes) == 4  # two heatmaps, two colorbars
    rr = meshes[0].get_array().reshape(5, 5)
    assert rr[4, 4] == int(10.0 * 2.0)                # w2 = 2, w1 = 10


def test_all_figures_are_saved(tmp_path):
    figs = figures.all_figures(grid_results())
    assert sorted(figs) == sorted(["figure6", "figure7", "figure8", "figure9",
                                   "heatmap_arrived", "heatmap_steps", "collisions"])
    figures.save(figs["figure6"], tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"
