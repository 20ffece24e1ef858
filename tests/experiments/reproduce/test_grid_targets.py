"""``scripts/grid_targets.py``: the twin-against-itself ceiling on a grid whose answer is
worked out by hand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra

from swarmphys.experiments.reproduce.paper import W1, W2  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[3] / "scripts" / "grid_targets.py"


@pytest.fixture(scope="module")
def grid_targets():
    spec = importlib.util.spec_from_file_location("grid_targets", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _df(cells: dict[tuple[float, float], list[int]]) -> pd.DataFrame:
    return pd.DataFrame([{W1: w1, W2: w2, "seed": s + 1, "arrived": a}
                         for (w1, w2), per_seed in cells.items() for s, a in enumerate(per_seed)])


def test_ceiling_by_hand(grid_targets):
    # A arrives on every seed, B on seed 1 only, C never; (5, 1) is a cell the paper
    # does not know, so its arrivals must not count.
    df = _df({(0.5, 0.1): [2, 1, 3], (0.5, 0.5): [1, 0, 0], (0.4, 0.5): [0, 0, 0],
              (5.0, 1.0): [4, 4, 4]})
    c = grid_targets.ceiling(df, [1, 2, 3])
    # seed 1 as the paper: {A, B} listed, the others' mean ≥ 0.5 gives {A}: recall 1/2,
    # precision 1. Seeds 2 and 3: {A} listed, {A, B} ours (B's mean is 0.5): 1 and 1/2.
    assert c["cells"] == 3 and c["listed_per_draw"] == [2, 1, 1]
    assert c["recall_each"] == [0.5, 1.0, 1.0] and c["precision_each"] == [1.0, 0.5, 0.5]
    assert c["recall"] == pytest.approx(2.5 / 3) and c["precision"] == pytest.approx(2 / 3)


def test_seed_ranges(grid_targets):
    assert grid_targets.seeds_arg("4-6") == [4, 5, 6]
    assert grid_targets.seeds_arg("1,3-4") == [1, 3, 4]


@pytest.mark.parametrize("text", ["6-4", "0", "0-2", "1,x"])
def test_seed_ranges_that_run_down_or_below_1_are_refused(grid_targets, text):
    with pytest.raises(ValueError):
        grid_targets.seeds_arg(text)


@pytest.mark.parametrize("extra, says", [
    (["--ceiling", "2"], "--ceiling: expected at least 2 seeds"),
    (["--ceiling", "2,2"], "--ceiling: expected at least 2 seeds"),
    (["--ceiling", "1-4"], "no run of seed(s) 4"),
    (["--seeds", "3-5"], "no run of seed(s) 4, 5"),
])
def test_a_ceiling_of_one_seed_or_an_absent_seed_is_refused(grid_targets, tmp_path, capsys,
                                                             extra, says):
    """One seed has no others to play the model (its recall came out 0, its precision
    NaN); a seed the results do not have was a KeyError."""
    path = tmp_path / "results.csv"
    _df({(0.5, 0.1): [2, 1, 3]}).assign(  # the columns every `reproduce` results file has
        status="ok", last_arrival_step=4000, robot_robot_episodes=0).to_csv(path, index=False)
    args = [str(path), "--seeds", "1-3", *extra]
    with pytest.raises(SystemExit) as e:
        grid_targets.main(args)
    assert e.value.code == 2 and says in capsys.readouterr().err


def test_a_file_that_is_not_reproduce_results_is_one_line_exit_2(grid_targets, tmp_path, capsys):
    path = tmp_path / "other.csv"
    _df({(0.5, 0.1): [2, 1, 3]}).assign(status="ok").to_csv(path, index=False)
    with pytest.raises(SystemExit) as e:
        grid_targets.main([str(path), "--seeds", "1-3"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and "lacks the metric columns last_arrival_step" in err
