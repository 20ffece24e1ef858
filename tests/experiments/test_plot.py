"""Figures of sweep results: one line per series, one cell per parameter pair, values equal
to means worked out by hand; PNG and SVG files from the command line."""

import io

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("matplotlib")

from matplotlib.collections import QuadMesh  # noqa: E402

from swarmphys.cli import main  # noqa: E402
from swarmphys.experiments.plot import plot_heatmap, plot_lines  # noqa: E402
from swarmphys.experiments.results import label  # noqa: E402

W1 = "behaviors.avoid_collision.weight"
W2 = "behaviors.move_to_goal.weight"


@pytest.fixture
def table():
    """w1 ∈ {4, 6, 8, 10} × w2 ∈ {0.1, 0.2, 0.3} × seeds {1, 2}; arrived = w1 + 10 w2 + seed."""
    rows = []
    for w1 in (4.0, 6.0, 8.0, 10.0):
        for w2 in (0.1, 0.2, 0.3):
            for seed in (1, 2):
                rows.append({W1: w1, W2: w2, "seed": seed, "arrived": w1 + 10 * w2 + seed,
                             "steps": 100})
    return pd.DataFrame(rows)


def test_lines_one_per_series_with_mean_over_seeds(table):
    fig = plot_lines(table, x=W2, y="arrived", series=(W1, [4, 8, 10]))
    ax = fig.axes[0]
    assert len(ax.lines) == 3
    for line, w1 in zip(ax.lines, (4, 8, 10)):
        np.testing.assert_array_equal(line.get_xdata(), [0.1, 0.2, 0.3])
        np.testing.assert_allclose(line.get_ydata(), [w1 + 1 + 1.5, w1 + 2 + 1.5, w1 + 3 + 1.5])
    assert ax.get_xlabel() == "w2 (move_to_goal.weight)"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["4", "8", "10"]
    assert len(ax.collections) == 3  # one spread band per line


def test_heatmap_has_a_cell_per_pair(table):
    fig = plot_heatmap(table, x="w1", y="w2", value="arrived")
    meshes = [c for c in fig.axes[0].collections if isinstance(c, QuadMesh)]
    assert len(meshes) == 1
    cells = np.asarray(meshes[0].get_array()).reshape(3, 4)
    expected = [[w1 + 10 * w2 + 1.5 for w1 in (4, 6, 8, 10)] for w2 in (0.1, 0.2, 0.3)]
    np.testing.assert_allclose(cells, expected)


def test_labels():
    assert label(W1) == "w1 (avoid_collision.weight)"
    assert label("robots.lidar.range") == "lidar.range"
    assert label("collision_events") == "collision events"


@pytest.mark.slow
def test_plot_and_summarize_commands(table, tmp_path, capsys):
    csv = tmp_path / "r.csv"
    table.to_csv(csv, index=False)
    png, svg = tmp_path / "f.png", tmp_path / "h.svg"
    assert main(["plot", str(csv), "--x", W2, "--y", "arrived", "--series",
                 f"{W1}=4,6,8,10", "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", str(csv), "--kind", "heatmap", "--x", W1, "--y", W2,
                 "--value", "arrived", "-o", str(svg)]) == 0
    assert "<svg" in svg.read_text()
    assert main(["plot", str(csv), "--x", W2, "--y", "arived", "-o", str(png)]) == 2
    assert "no column 'arived'" in capsys.readouterr().err
    assert main(["plot", str(csv), "--x", W2, "--y", "arrived", "-o", str(tmp_path / "f.txt")]) == 2
    capsys.readouterr()
    assert main(["summarize", str(csv), "--metrics", "arrived", "--csv"]) == 0
    out = pd.read_csv(io.StringIO(capsys.readouterr().out))
    assert len(out) == 12
    first = out.iloc[0]
    assert (first[W1], first[W2], first["runs"]) == (4.0, 0.1, 2)
    assert first["arrived mean"] == 6.5
    assert first["arrived std"] == pytest.approx(np.std([6.0, 7.0], ddof=1))


def test_one_column_in_two_roles_is_a_one_line_error(table, tmp_path, capsys):
    csv = tmp_path / "r.csv"
    table.to_csv(csv, index=False)
    out = str(tmp_path / "f.png")
    for args, expected in [
            (["--kind", "heatmap", "--x", "w1", "--y", "w1", "--value", "arrived"],
             f"--x and --y are both {W1}"),
            (["--kind", "heatmap", "--x", "w1", "--y", "w2", "--value", "w2"],
             f"--y and --value are both {W2}"),
            (["--x", "w1", "--y", "arrived", "--series", "w1"],
             f"--x and --series are both {W1}"),
            (["--x", "w1", "--y", "w2"], f"--y {W2}: is a swept parameter, expected a metric")]:
        assert main(["plot", str(csv), *args, "-o", out]) == 2, args
        err = capsys.readouterr().err.strip()
        assert err == f"error: {expected}: they must be different columns" or \
            err == f"error: {expected}", err
    assert not (tmp_path / "f.png").exists()


def test_heatmap_has_one_even_cell_per_value_labelled_with_it():
    """An uneven grid (0.1, 0.2, 1, 5) gets four equal cells, ticks at their centres
    labelled 0.1 … 5, as reproduce's heatmaps draw it."""
    rows = [{W1: w1, W2: w2, "seed": 1, "arrived": w1 * w2}
            for w1 in (0.1, 0.2, 1.0, 5.0) for w2 in (0.5, 2.0)]
    fig = plot_heatmap(pd.DataFrame(rows), x="w1", y="w2", value="arrived")
    ax = fig.axes[0]
    np.testing.assert_allclose(ax.get_xticks(), [0.5, 1.5, 2.5, 3.5])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.1", "0.2", "1", "5"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["0.5", "2"]
    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    np.testing.assert_allclose(mesh.get_coordinates()[0, :, 0], [0, 1, 2, 3, 4])
    assert ax.get_legend() is None  # every cell has a value: no key


def test_heatmap_keys_its_empty_cells(table):
    """Drop the (w1 8, w2 0.2) runs: that cell is masked and the key says what blank is."""
    gap = table[~((table[W1] == 8.0) & (table[W2] == 0.2))]
    fig = plot_heatmap(gap, x="w1", y="w2", value="arrived")
    ax = fig.axes[0]
    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    cells = np.ma.asarray(mesh.get_array()).reshape(3, 4)
    assert np.ma.getmaskarray(cells).sum() == 1 and np.ma.getmaskarray(cells)[1, 2]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == ["no value: no run, or no run with a value"]
