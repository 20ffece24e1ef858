"""The paper's figures, heatmaps and the collisions figure (``reproduce``'s figures), on
a small synthetic grid of results."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra

from matplotlib.collections import QuadMesh  # noqa: E402
from reproduce_helpers import results  # noqa: E402

from swarmphys.experiments.reproduce import figures  # noqa: E402
from swarmphys.experiments.reproduce.paper import FIGURES, W1  # noqa: E402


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


def ours(ax):
    return [ln for ln in ax.lines if not ln.get_label().startswith("paper")]


@pytest.mark.slow  # 0.3 s or more in a warm quick run (testing.md)
def test_paper_figures_draw_one_mean_line_per_series():
    df = grid_results()
    for spec in FIGURES:
        fig = figures.paper_figure(df, spec, paper=False)
        ax = fig.axes[0]
        assert len(ax.lines) == 4
        assert [t.get_text() for t in ax.get_legend().get_texts()] == \
            [f"{'w1' if spec.series == W1 else 'w2'} = {v:g}" for v in spec.values]
        assert len(ax.collections) == 4  # min-max bands
        assert len(ours(figures.paper_figure(df, spec).axes[0])) == 4
    fig6 = figures.paper_figure(df, FIGURES[0])
    x, y = ours(fig6.axes[0])[0].get_data()          # w1 = 4: arrived = 4 % 3 + seed
    assert list(x) == [0.1, 0.2, 1.0, 1.5, 2.0]
    assert np.allclose(y, 2.5)
    fig9 = figures.paper_figure(df, FIGURES[3])
    x, y = ours(fig9.axes[0])[0].get_data()          # w2 = 0.1: steps 100 s + w1
    assert list(x) == [0.1, 4.0, 6.0, 8.0, 10.0]
    assert np.isnan(y[0]) and np.allclose(y[1:], [154, 156, 158, 160])


@pytest.mark.slow
def test_paper_figures_overlay_the_papers_own_points():
    df = grid_results()                              # w1 from 0.1 to 10, w2 from 0.1 to 2
    fig8 = figures.paper_figure(df, FIGURES[2]).axes[0]   # arrived against w1, w2 = 0.1 first
    paper = {ln.get_label(): ln.get_data() for ln in fig8.lines
             if ln.get_label().startswith("paper")}
    x, y = paper["paper, w2 = 0.1"]                  # Table 1's row w2 = 0.1, zeros at w1 < 0.3
    assert np.allclose(x, [k / 10 for k in range(1, 11)])
    assert list(y) == [0, 0, 4, 3, 5, 7, 5, 7, 6, 3]
    x, y = paper["paper, w2 = 1.5"]                  # w1 ≤ 1 above w2 = 0.3: all zeros
    assert len(x) == 10 and not any(y)
    fig9 = figures.paper_figure(df, FIGURES[3]).axes[0]   # steps: only the listed rows
    x, y = next(ln.get_data() for ln in fig9.lines if ln.get_label() == "paper, w2 = 0.2")
    assert np.allclose(x, [0.6, 0.7, 0.8, 0.9, 1.0])
    assert list(y) == [2307, 2450, 2982, 2679, 2594]
    fig6 = figures.paper_figure(df, FIGURES[0]).axes[0]   # arrived against w2 ≤ 2, w1 = 10
    x, y = next(ln.get_data() for ln in fig6.lines if ln.get_label() == "paper, w1 = 10")
    assert list(x) == [2.0] and list(y) == [1]       # Table 2's (10, 2, 1); w2 < 2 unknown


def test_heatmap_outlines_the_papers_listed_cells():
    from matplotlib.patches import Rectangle

    rows = [(a, b, 1, 0, None, 0, 0) for a in (0.5, 0.6, 9.5) for b in (0.1, 2.0)]
    ax = figures.heatmap(results(rows), "arrived", paper=True).axes[0]
    boxes = sorted(p.get_xy() for p in ax.patches if isinstance(p, Rectangle))
    # listed: (0.5, 0.1) 5 robots, (0.6, 0.1) 7, (9.5, 2.0) 2; not (0.5, 2), (0.6, 2), (9.5, 0.1)
    assert boxes == [(0, 0), (1, 0), (2, 1)]
    assert not figures.heatmap(results(rows), "arrived").axes[0].patches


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


@pytest.mark.slow
def test_all_figures_are_saved(tmp_path):
    figs = figures.all_figures(grid_results())
    assert sorted(figs) == sorted(["figure6", "figure7", "figure8", "figure9",
                                   "heatmap_arrived", "heatmap_steps", "collisions"])
    figures.save(figs["figure6"], tmp_path / "f.png")
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


def test_paths_figure_marks_how_each_robot_ended(tmp_path):
    from swarmphys.core.records.trajectory import Trajectory, write_trajectory
    from swarmphys.core.simulation import Simulation
    from swarmphys.core.swarm.status import Status
    from swarmphys.spec.loading import load_scenario

    runs = {}
    for model in ("kinematic", "rigid"):   # (1, 2): the fast swarm's crashes and arrivals
        sim = Simulation(load_scenario("paper/square9", [
            f"physics.contacts={model}", "behaviors.avoid_collision.weight=1",
            "behaviors.move_to_goal.weight=2", "max_steps=400"]), record_trajectory=True)
        sim.run()
        write_trajectory(sim, tmp_path / f"{model}.npz")
        runs[model] = (Trajectory(tmp_path / f"{model}.npz"), sim)
    fig = figures.paths_figure({m: t for m, (t, _) in runs.items()})
    assert len(fig.axes) == 2
    for ax, (model, (_, sim)) in zip(fig.axes, runs.items()):
        arrived = int((sim.status == Status.ARRIVED).sum())
        crashed = int((sim.status == Status.CRASHED).sum())
        assert ax.get_title().startswith(
            f"{model}: {arrived} arrived, {crashed} crashed, {9 - arrived - crashed} left; "
            f"{sim.steps} steps")
        path_lines = [ln for ln in ax.lines if ln.get_linestyle() == "-"]
        assert len(path_lines) == 9
        greens = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_color() == "green"]
        assert len(greens) == arrived
    assert arrived + crashed > 0
