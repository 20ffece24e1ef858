"""``scripts/grid_targets.py``: the twin-against-itself ceiling on a grid whose answer is
worked out by hand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pandas as pd
import pytest

from swarmphys.experiments.reproduce.paper import W1, W2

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
