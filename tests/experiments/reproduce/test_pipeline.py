"""``swarmphys reproduce`` end to end on a tiny grid, and its bad-input paths.

``reproduce --model``: one contact model, or both side by side, on a tiny grid."""

from __future__ import annotations

import json

import pandas as pd
import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra

from swarmphys.cli import main  # noqa: E402
from swarmphys.errors import UsageError  # noqa: E402
from swarmphys.experiments import reproduce as reproduce_package  # noqa: E402
from swarmphys.experiments import results  # noqa: E402
from swarmphys.experiments.reproduce import PAPER_SCENARIO, pipeline  # noqa: E402
from swarmphys.experiments.reproduce.paper import W1, W2  # noqa: E402
from swarmphys.experiments.reproduce.tables import MODEL_COLUMNS, paper_table  # noqa: E402

TINY = ["--w1", "0.5,4", "--w2", "0.3,2", "--seeds", "2", "--set", "max_steps=120",
        "--jobs", "1", "--quiet"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    assert main(["reproduce", "--out", str(out), *TINY]) == 0
    return out


@pytest.mark.slow
def test_writes_every_output(tiny):
    names = {p.name for p in tiny.iterdir()}
    assert {"results.csv", "table1.md", "table2.md", "claims.md", "claims.json", "run.json",
            "README.md", "figure6.png", "figure7.png", "figure8.png", "figure9.png",
            "heatmap_arrived.png", "heatmap_steps.png", "collisions.png"} <= names


@pytest.mark.slow
def test_results_have_one_row_per_run_and_seed(tiny):
    df = pd.read_csv(tiny / "results.csv")
    assert len(df) == 2 * 2 * 2
    assert sorted(set(zip(df[W1], df[W2]))) == [(0.5, 0.3), (0.5, 2.0), (4.0, 0.3), (4.0, 2.0)]
    assert df.groupby([W1, W2])["seed"].nunique().eq(2).all()
    assert (df["steps"] <= 120).all()
    meta = json.loads((tiny / "run.json").read_text())
    assert meta["runs"] == 8 and meta["w1"] == [0.5, 4.0] and len(meta["seeds"]) == 2
    assert meta["overrides"] == ["max_steps=120"]
    from swarmphys import load_scenario

    assert meta["scenario_hash"] == load_scenario(PAPER_SCENARIO, ["max_steps=120"]).digest()


@pytest.mark.slow  # the module's tiny reproduce run
def test_seeds_jitter_the_start(tiny):
    """Different seeds start from different (jittered) positions, so runs differ."""
    df = pd.read_csv(tiny / "results.csv")
    one = df[(df[W1] == 4.0) & (df[W2] == 2.0)]
    assert one["mean_speed"].nunique() == 2


@pytest.mark.slow  # the module's tiny reproduce run
def test_check_prints_the_seven_verdicts(tiny, capsys):
    assert main(["reproduce", "--check", "--out", str(tiny)]) == 0
    out = capsys.readouterr().out
    for n in range(1, 8):
        assert f"claim {n}: " in out
    claims = json.loads((tiny / "claims.json").read_text())
    assert [c["number"] for c in claims] == list(range(1, 8))
    assert all(c["verdict"] in ("holds", "does not hold", "not testable") for c in claims)


@pytest.mark.slow  # the module's tiny reproduce run
def test_read_reproduction_keeps_the_experiments_finished_runs_unlike_the_general_reader(
        tmp_path):
    head = "seed,arrived,last_arrival_step,robot_robot_episodes,status,error"
    mine = tmp_path / "mine.csv"
    mine.write_text(f"{W1},{W2},{head}\n0.5,0.3,0,9,40,2,ok,\n0.5,0.3,1,,,,error,boom\n")
    assert len(results.read_results(mine)) == 2                   # every run, failed too
    df = pipeline.read_reproduction(mine)
    assert list(df["seed"]) == [0] and list(df["arrived"]) == [9]  # the finished one only
    other = tmp_path / "other.csv"
    other.write_text(f"robots.count,{head}\n4,0,3,40,0,ok,\n")
    assert len(results.read_results(other)) == 1
    with pytest.raises(UsageError, match="not the results of `swarmphys reproduce`"):
        pipeline.read_reproduction(other)
    assert reproduce_package.read_results is pipeline.read_reproduction   # the former name


def test_check_without_results_is_a_usage_error(tmp_path, capsys):
    assert main(["reproduce", "--check", "--out", str(tmp_path)]) == 2
    assert "results.csv does not exist" in capsys.readouterr().err


@pytest.mark.slow  # the module's tiny reproduce run
def test_check_on_another_sweeps_results_is_a_one_line_error(tiny, tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    df = pd.read_csv(tiny / "results.csv")
    df.drop(columns=W2).rename(columns={W1: "robots.count"}).to_csv(other / "results.csv",
                                                                     index=False)
    assert main(["reproduce", "--check", "--out", str(other)]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: {other / 'results.csv'}: not the results of `swarmphys reproduce`: "
                   f"it sweeps robots.count, the experiment sweeps exactly {W1} (w1) and "
                   f"{W2} (w2)\n")
    df.drop(columns="robot_robot_episodes").to_csv(other / "results.csv", index=False)
    assert main(["reproduce", "--check", "--out", str(other)]) == 2
    assert "lacks the metric columns robot_robot_episodes" in capsys.readouterr().err


def test_bad_override_exits_2_before_running(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["reproduce", "--out", str(out), "--set", "robots.count=-1"]) == 2
    assert "robots.count" in capsys.readouterr().err
    assert not (out / "results.csv").exists()


def test_bad_weight_list_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--out", str(tmp_path), "--w1", "a,b"])
    assert e.value.code == 2


def test_paper_scenario_is_the_papers_setup():
    from swarmphys import load_scenario

    sc = load_scenario(PAPER_SCENARIO)
    assert sc.robots.count == 9 and sc.robots.formation.type == "grid"
    assert sc.robots.lidar.rays == 12
    assert sc.robots.formation.jitter > 0
    assert len(sc.obstacles) == 1
    assert set(sc.behaviors) >= {"avoid_collision", "move_to_goal"}
    assert sc.behaviors["avoid_collision"]["mode"] == "perpendicular"
    assert sc.leader.type == "virtual"


def test_sensitivity_table_has_a_column_per_variant(tmp_path):
    from swarmphys.experiments.reproduce import sensitivity

    text = sensitivity(tmp_path, variants={"short": ("max_steps=60",),
                                           "short, long lidar": ("max_steps=60",
                                                                 "robots.lidar.range=1.0")},
                       w1s=(0.5, 4.0), w2s=(0.3, 2.0), seeds=2, jobs=1, progress=False)
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| Claim | short (`max_steps=60`) | short, long lidar")
    assert len(rows) == 1 + 7 + 2
    assert all(r.count("|") == 4 for r in rows)
    assert sorted(p.name for p in (tmp_path / "sensitivity").iterdir()) == [
        "sensitivity.md", "short.csv", "short__long_lidar.csv"]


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


@pytest.mark.slow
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


@pytest.mark.slow
@pytest.mark.parametrize("number", [1, 2])
def test_side_by_side_table_has_paper_and_each_model_and_their_numbers(runs, number):
    dfs = {m: pipeline.read_reproduction(runs / "both" / m / "results.csv")
           for m in pipeline.MODELS}
    table = pipeline.side_by_side(dfs, number)
    assert list(table.columns) == ["w1", "w2", "paper_arrived", "paper_steps"] + [
        f"{m}_{c}" for m in ("kinematic", "rigid") for c in MODEL_COLUMNS]
    alone = {"kinematic": runs / "kinematic", "rigid": runs / "default"}
    for model, folder in alone.items():
        mine = paper_table(pipeline.read_reproduction(folder / "results.csv"), number)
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


@pytest.mark.slow
def test_claims_have_a_verdict_per_model(runs):
    claims = json.loads((runs / "both" / "claims.json").read_text())
    assert list(claims) == ["kinematic", "rigid"]
    alone = json.loads((runs / "default" / "claims.json").read_text())
    assert [c["verdict"] for c in claims["rigid"]] == [c["verdict"] for c in alone]
    rows = [line for line in (runs / "both" / "claims.md").read_text().splitlines()
            if line.startswith("| ") and line[2].isdigit()]
    assert len(rows) == 7 and all(r.count("**") == 4 for r in rows)


@pytest.mark.slow
def test_check_both_prints_each_models_verdicts(runs, capsys):
    assert main(["reproduce", "--check", "--model", "both", "--out", str(runs / "both")]) == 0
    out = capsys.readouterr().out
    assert out.count("claim 7: ") == 2 and "contact model kinematic:" in out


def test_model_rigid_on_the_rigid_paper_adds_no_override():
    assert pipeline.model_overrides(pipeline.PAPER_SCENARIO, ["dt=0.1"], "rigid") == ["dt=0.1"]
    assert pipeline.model_overrides("paper/square9_kinematic", [], "rigid") == [
        "physics.contacts=rigid"]


@pytest.mark.slow
def test_calibrated_gives_each_model_its_fitted_scenario(tmp_path):
    """``--calibrated`` without ``--model`` runs both models, each its own fitted file."""
    both, alone = tmp_path / "both", tmp_path / "alone"
    assert main(["reproduce", "--out", str(both), "--calibrated", *GRID]) == 0
    for model in pipeline.MODELS:
        assert main(["reproduce", "--out", str(alone / model), "--scenario",
                     f"paper/calibrated_{model}", "--model", model, *GRID]) == 0
        pd.testing.assert_frame_equal(_csv(both / model)[SAME], _csv(alone / model)[SAME])
        meta = json.loads((both / model / "run.json").read_text())
        assert meta["scenario"] == f"paper/calibrated_{model}"
        assert meta["overrides"] == ["max_steps=260"]   # the fitted file has its own model
        assert meta["added_overrides"] == []
    top = json.loads((both / "run.json").read_text())
    assert top["scenario"] == "paper/calibrated_kinematic and paper/calibrated_rigid"


def test_calibrated_and_scenario_together_exit_2(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path / "o"), "--calibrated", "--scenario",
                 "paper/square9", *GRID]) == 2
    assert "--calibrated and --scenario" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("command, option", [
    (["reproduce", "--w1", "0.5", "--w2", "0.3", "--quiet"], "--jobs"),
    (["reproduce", "--w1", "0.5", "--w2", "0.3", "--quiet"], "--seeds"),
    (["sweep", "square9", "--param", "behaviors.move_to_goal.weight=0.1,0.2"], "--jobs"),
    (["sweep", "square9", "--param", "behaviors.move_to_goal.weight=0.1,0.2"], "--seeds"),
])
def test_zero_jobs_or_seeds_are_refused_before_anything_is_written(tmp_path, cli, command,
                                                                   option):
    out = tmp_path / ("results.csv" if command[0] == "sweep" else "repro")
    code, _, err = cli(*command, option, "0", "--out", out)
    assert code == 2 and f"{option} 0: expected at least 1" in err
    assert err.count("\n") == 1 and not out.exists()


@pytest.mark.slow  # two reproduce runs of the grid (22 s at load 7)
def test_a_named_scenario_without_model_runs_its_own_contact_model(tmp_path, capsys):
    """``--scenario paper/calibrated_kinematic`` with no ``--model`` runs kinematic
    contacts: no override is added, and the runs are those of ``--model kinematic``."""
    from swarmphys import load_scenario

    own, kin, rigid = tmp_path / "own", tmp_path / "kin", tmp_path / "rigid"
    scenario = "paper/calibrated_kinematic"
    assert load_scenario(scenario).physics.contacts == "kinematic"
    assert main(["reproduce", "--out", str(own), "--scenario", scenario, *GRID]) == 0
    assert "adds" not in capsys.readouterr().out
    meta = json.loads((own / "run.json").read_text())
    assert meta["overrides"] == ["max_steps=260"] and meta["added_overrides"] == []
    assert meta["scenario_hash"] == load_scenario(scenario, ["max_steps=260"]).digest()
    assert main(["reproduce", "--out", str(kin), "--scenario", scenario, "--model",
                 "kinematic", *GRID]) == 0
    pd.testing.assert_frame_equal(_csv(own)[SAME], _csv(kin)[SAME])
    # an override reproduce adds is printed and written in run.json
    assert main(["reproduce", "--out", str(rigid), "--scenario", scenario, "--model", "rigid",
                 *GRID]) == 0
    out = capsys.readouterr().out
    assert f"--model rigid adds physics.contacts=rigid to {scenario}" in out
    meta = json.loads((rigid / "run.json").read_text())
    assert meta["added_overrides"] == ["physics.contacts=rigid"]
    assert meta["overrides"] == ["max_steps=260", "physics.contacts=rigid"]
    assert not _csv(own)[SAME].equals(_csv(rigid)[SAME])


@pytest.mark.slow
def test_seeds_takes_a_range(tmp_path):
    out = tmp_path / "fresh"
    assert main(["reproduce", "--out", str(out), "--w1", "9.5", "--w2", "2", "--seeds", "4-6",
                 "--set", "max_steps=60", "--jobs", "1", "--quiet"]) == 0
    assert sorted(pd.read_csv(out / "results.csv")["seed"]) == [4, 5, 6]
    assert json.loads((out / "run.json").read_text())["seeds"] == [4, 5, 6]


@pytest.mark.parametrize("text, says", [
    ("6-4", "the range runs down"), ("0", "expected at least 1"),
    ("x", "expected a count N"), ("4-", "expected a count N"), ("4-5-6", "expected a count N"),
    ("1.5", "expected a count N")])
def test_bad_seeds_are_one_line_exit_2(tmp_path, cli, text, says):
    out = tmp_path / "repro"
    code, _, err = cli("reproduce", "--w1", "0.5", "--w2", "0.3", "--quiet", "--seeds", text,
                       "--out", out)
    assert code == 2 and f"--seeds {text}: " in err and says in err
    assert err.count("\n") == 1 and not out.exists()


@pytest.mark.slow
def test_runs_and_check_print_the_score_and_write_it(tiny, cli):
    """The scoring rule is printed for any results file (``--check`` included) and
    written into score.json; ``--check --seeds`` scores those seeds only."""
    scored = json.loads((tiny / "score.json").read_text())
    # (0.5, 0.3), (0.5, 2) and (4, 2) are cells the paper knows (zeros); (4, 0.3) is not
    assert scored["cells"] == 3 and scored["listed"] == 0 and scored["seeds"] == [1, 2]
    code, out, _ = cli("reproduce", "--check", "--out", tiny)
    assert code == 0 and "score over 3 known cells (0 listed), seeds 1,2, 6 runs" in out
    assert f"log-likelihood of the paper's table: {scored['ll']:.1f}" in out
    code, out, _ = cli("reproduce", "--check", "--out", tiny, "--seeds", "2-2")
    assert code == 0 and "seeds 2, 3 runs" in out
    code, _, err = cli("reproduce", "--check", "--out", tiny, "--seeds", "2-4")
    assert code == 2 and "no run of seed(s) 3, 4" in err and err.count("\n") == 1
