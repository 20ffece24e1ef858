"""The paper's figures, heatmaps and the collisions figure (``reproduce``'s figures), on
a small synthetic grid of results."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import QuadMesh
from reproduce_helpers import results

from swarmphys.experiments.reproduce import figures
from swarmphys.experiments.reproduce.paper import FIGURES, W1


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
