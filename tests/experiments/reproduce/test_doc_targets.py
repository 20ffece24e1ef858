"""The numbers of docs/guide/reproduction.md's fresh-seed targets come from the assets:
the table is regenerated from ``docs/assets/reproduction/fresh/runs_<model>.csv.gz``
(per-seed runs, seeds 4–8) and ``calibrated/cells_<model>.csv.gz`` (per-cell summaries
of seeds 1–3) and must be in the guide as it is."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from swarmphys.experiments.reproduce import targets
from swarmphys.experiments.results import ok_rows

ROOT = Path(__file__).resolve().parents[3]
ASSETS = ROOT / "docs" / "assets" / "reproduction"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"
MODELS = ("kinematic", "rigid")


@pytest.fixture(scope="module")
def data():
    fresh = {m: ok_rows(pd.read_csv(ASSETS / "fresh" / f"runs_{m}.csv.gz")) for m in MODELS}
    summaries = {m: pd.read_csv(ASSETS / "calibrated" / f"cells_{m}.csv.gz") for m in MODELS}
    return fresh, summaries


@pytest.mark.slow
def test_the_fresh_seed_targets_table_is_the_assets(data):
    table = targets.targets_markdown(*data)
    text = GUIDE.read_text(encoding="utf-8")
    assert table in text


def test_the_fresh_runs_are_seeds_the_fit_never_saw(data):
    fresh, _ = data
    for df in fresh.values():
        assert sorted(df["seed"].unique()) == [4, 5, 6, 7, 8]
        assert df.groupby(list(df.columns[:2]))["seed"].nunique().eq(5).all()


def test_table_1_numbers_of_what_physics_changes_are_the_summaries(data):
    """"Table 1's 16 cells on the grid: 4.25 robots against 2.50" (rigid, kinematic)."""
    _, summaries = data
    rigid = targets.summary_measures(summaries["rigid"])["table_1_mean"]
    kinematic = targets.summary_measures(summaries["kinematic"])["table_1_mean"]
    sentence = (f"Table 1's 16 cells on the grid, seeds 1–3: {rigid:.2f}\nrobots against "
                f"{kinematic:.2f}, paper 4.62")
    assert (rigid, kinematic) == (4.25, 2.5)
    assert sentence in GUIDE.read_text(encoding="utf-8")


def test_the_moving_robot_contacts_sentence_is_the_event_assets():
    """The guide's count of robot–robot episodes between moving robots and with a wreck
    in the 12 event files (seed 4, 6 cells × 2 models)."""
    from swarmphys.experiments.reproduce.claims import moving_episodes

    files = sorted((ASSETS / "fresh" / "events").glob("*.csv"))
    assert len(files) == 12
    split = [moving_episodes(pd.read_csv(f)) for f in files]
    moving = sum(s["moving"] for s in split)
    wreck = sum(s["with_wreck"] for s in split)
    sentence = (f"{moving + wreck} robot–robot episodes of these 12 runs, {moving} are "
                f"between two moving robots and {wreck} with a wreck")
    assert sentence in GUIDE.read_text(encoding="utf-8")


def test_the_old_claim_3_counterexample_is_the_rigid_summary(data):
    """"rigid has 52 cells below ratio 2 with arrivals, the lowest ratio 0.14"."""
    _, summaries = data
    c = summaries["rigid"]
    below = c[(c["w1"] / c["w2"] < 2) & (c["seeds_arrived"] > 0)]
    text = " ".join(GUIDE.read_text(encoding="utf-8").split())
    assert (f"rigid has {len(below)} cells below ratio 2 with arrivals, the lowest ratio "
            f"{(below['w1'] / below['w2']).min():.2f}") in text
