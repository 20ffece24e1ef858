"""``reproduce --model``: one contact model, or both side by side, on a tiny grid."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from swarmphys.cli import main
from swarmphys.experiments.reproduce import pipeline
from swarmphys.experiments.reproduce.tables import MODEL_COLUMNS, paper_table

GRID = ["--w1", "0.5,9.5", "--w2", "0.1,2", "--seeds", "2", "--set", "max_steps=260",
        "--jobs", "1", "--quiet"]
SAME = ["arrived", "last_arrival_step", "steps", "robot_robot_episodes", "mean_speed"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("models")
    for name, extra in (("both", ["--model", "both"]), ("kinematic", ["--model", "kinematic"]),
                        ("default", [])):
        assert main(["reproduce", "--out", str(root / name), *GRID, *extra]) == 0
    return root


def _csv(folder):
    return pd.read_csv(folder / "results.csv").sort_values(
        [pipeline.W1, pipeline.W2, "seed"]).reset_index(drop=True)


def test_each_model_runs_into_its_folder_with_the_per_model_numbers(runs):
    both = runs / "both"
    for name in pipeline.BOTH_NAMES:
        assert (both / name).is_file()
    for model, alone in (("kinematic", "kinematic"), ("rigid", "default")):
        assert {p for p in pipeline.output_names() if not p.startswith("sensitivity")} <= {
            p.name for p in (both / model).iterdir()}
        pd.testing.assert_frame_equal(_csv(both / model)[SAME], _csv(runs / alone)[SAME])
    meta = json.loads((runs / "kinematic" / "run.json").read_text())
    assert meta["overrides"] == ["max_steps=260", "physics.contacts=kinematic"]
    assert json.loads((runs / "default" / "run.json").read_text())["overrides"] == [
        "max_steps=260"]
    # the two models are different runs: kinematic robots do not push back
    assert not _csv(both / "kinematic")[SAME].equals(_csv(both / "rigid")[SAME])


@pytest.mark.parametrize("number", [1, 2])
def test_side_by_side_table_has_paper_and_each_model_and_their_numbers(runs, number):
    dfs = {m: pipeline.read_results(runs / "both" / m / "results.csv") for m in pipeline.MODELS}
    table = pipeline.side_by_side(dfs, number)
    assert list(table.columns) == ["w1", "w2", "paper_arrived", "paper_steps"] + [
        f"{m}_{c}" for m in ("kinematic", "rigid") for c in MODEL_COLUMNS]
    alone = {"kinematic": runs / "kinematic", "rigid": runs / "default"}
    for model, folder in alone.items():
        mine = paper_table(pipeline.read_results(folder / "results.csv"), number)
        ran = mine.dropna(subset=["seeds"])
        assert len(ran)
        joined = table.merge(ran, on=["w1", "w2"])
        assert len(joined) == len(ran)
        for c in MODEL_COLUMNS:
            pd.testing.assert_series_equal(joined[f"{model}_{c}"], joined[c],
                                           check_names=False, check_dtype=False)
        assert (joined["paper_arrived_x"] == joined["paper_arrived_y"]).all()
        if number == 2:  # w1 = 9.5, w2 = 2 reaches the target within the 260 steps
            assert joined["seeds_arrived"].sum() > 0 and joined["steps_median"].notna().any()
    text = (runs / "both" / f"table{number}.md").read_text()
    header = next(line for line in text.splitlines() if line.startswith("| w1"))
    assert header.count("|") == 4 + 3 * 2 + 1
    assert "kinematic: arrived (mean ± sd)" in header and "rigid: steps (median)" in header
    rows = [line for line in text.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == len(table)


def test_claims_have_a_verdict_per_model(runs):
    claims = json.loads((runs / "both" / "claims.json").read_text())
    assert list(claims) == ["kinematic", "rigid"]
    alone = json.loads((runs / "default" / "claims.json").read_text())
    assert [c["verdict"] for c in claims["rigid"]] == [c["verdict"] for c in alone]
    rows = [line for line in (runs / "both" / "claims.md").read_text().splitlines()
            if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == 7 and all(r.count("**") == 4 for r in rows)


def test_check_both_prints_each_models_verdicts(runs, capsys):
    assert main(["reproduce", "--check", "--model", "both", "--out", str(runs / "both")]) == 0
    out = capsys.readouterr().out
    assert out.count("claim 7: ") == 2 and "contact model kinematic:" in out


def test_model_rigid_on_the_rigid_paper_adds_no_override():
    assert pipeline.model_overrides(pipeline.PAPER_SCENARIO, ["dt=0.1"], "rigid") == ["dt=0.1"]
    assert pipeline.model_overrides("paper/square9_kinematic", [], "rigid") == [
        "physics.contacts=rigid"]
