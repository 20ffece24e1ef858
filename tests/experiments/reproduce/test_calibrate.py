"""``swarmphys calibrate`` on a small synthetic problem with a known answer, its
resumable study, Ctrl-C, and its bad-input paths; the loss of ``reproduce.fit``."""

from __future__ import annotations

import csv
import math

import pytest

pytest.importorskip("optuna")

from swarmphys.cli import main  # noqa: E402
from swarmphys.errors import UsageError  # noqa: E402
from swarmphys.experiments.reproduce import fit  # noqa: E402
from swarmphys.experiments.reproduce.paper import W1, W2, KnownCell  # noqa: E402
from swarmphys.spec.loading import read_yaml_file  # noqa: E402

SCENARIO = "paper/square9_kinematic"
SETS = ["max_steps=300", "obstacles=[]"]
"""The paper's swarm with nothing in the way: every robot arrives, in steps ∝ 1 / (w2 · speed)."""
TRUE_SPEED = 0.1
START_SPEED = 0.15
"""The scenario the fit starts from (its first trial) is off by half."""
TOLERANCE = 0.05
"""The fitted goal speed must be within 5 % of the value the data was made with."""
CELLS = ((1.0, 2.0), (5.0, 2.5), (1.0, 3.0))


@pytest.fixture(scope="module")
def data_csv(tmp_path_factory):
    """The known cells as swarmphys itself gives them at goal speed 0.1 on seeds 1, 2."""
    _, data, _ = read_yaml_file(SCENARIO)
    cells = [KnownCell(a, b, 0, None, "probe") for a, b in CELLS]
    m = fit.evaluate(data, [*SETS, f"behaviors.move_to_goal.speed={TRUE_SPEED}"], cells, [1, 2])
    path = tmp_path_factory.mktemp("syn") / "cells.csv"
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["w1", "w2", "arrived", "steps"])
        for r in m["rows"]:
            w.writerow([r["w1"], r["w2"], sum(r["arrived"]) / len(r["arrived"]), r["steps"]])
    assert all(r["steps"] is not None for r in m["rows"])  # a steps signal in every cell
    return path


def _args(out, data_csv, trials, *extra):
    args = ["calibrate", "--out", str(out), "--scenario", SCENARIO, "--data", str(data_csv),
            "--param", "goal_speed", "--seeds", "2", "--report-seeds", "1",
            "--trials", str(trials), "--weights", "claims_missed=0", "--quiet", *extra]
    for s in [*SETS, f"behaviors.move_to_goal.speed={START_SPEED}"]:
        args += ["--set", s]
    return args


@pytest.fixture(scope="module")
def fitted(tmp_path_factory, data_csv):
    out = tmp_path_factory.mktemp("cal")
    assert main(_args(out, data_csv, 20)) == 0
    return out


def _trials(out):
    with open(out / "trials.csv", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_recovers_the_goal_speed_the_data_was_made_with(fitted):
    text = (fitted / "best_kinematic.yaml").read_text(encoding="utf-8")
    _, best, _ = read_yaml_file(fitted / "best_kinematic.yaml")
    speed = best["behaviors"]["move_to_goal"]["speed"]
    assert abs(speed - TRUE_SPEED) <= TOLERANCE * TRUE_SPEED, speed
    assert best["obstacles"] == [] and best["max_steps"] == 300
    assert "#   behaviors.move_to_goal.speed = " in text
    assert "On fresh seeds [3]" in text
    rows = _trials(fitted)
    assert len(rows) == 20
    assert float(rows[0]["goal_speed"]) == START_SPEED
    best_row = min((r for r in rows if r["state"] == "complete"), key=lambda r: float(r["loss"]))
    assert float(best_row["goal_speed"]) == speed
    assert float(best_row["loss"]) < 0.05
    far = [float(r["loss"]) for r in rows if abs(float(r["goal_speed"]) - TRUE_SPEED) > 0.03]
    assert far and min(far) > 5 * float(best_row["loss"])


@pytest.mark.slow
def test_seeds_are_reported_and_bad_trials_pruned(fitted):
    import optuna

    study = optuna.load_study(study_name="calibrate",
                              storage=f"sqlite:///{fitted / 'study.db'}")
    done = [t for t in study.trials if t.state.name == "COMPLETE"]
    pruned = [t for t in study.trials if t.state.name == "PRUNED"]
    assert all(sorted(t.intermediate_values) == [0, 1] for t in done)
    assert pruned and all(sorted(t.intermediate_values) == [0] for t in pruned)
    report = (fitted / "fit_report.md").read_text(encoding="utf-8")
    assert "report seeds [3]" in report and "pruned" in report
    assert (fitted / "history.png").stat().st_size > 1000


@pytest.mark.slow
def test_the_same_command_continues_the_study(tmp_path, data_csv):
    assert main(_args(tmp_path, data_csv, 3)) == 0
    first = _trials(tmp_path)
    assert main(_args(tmp_path, data_csv, 5)) == 0
    again = _trials(tmp_path)
    assert len(first) == 3 and len(again) == 5
    assert again[:3] == first[:3]


@pytest.mark.slow
def test_ctrl_c_keeps_the_finished_trials_and_the_study_resumes(tmp_path, data_csv,
                                                                 monkeypatch, capsys):
    calls = {"n": 0}
    real = fit.evaluate

    def interrupt_third(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    from swarmphys.experiments.reproduce import calibrate

    monkeypatch.setattr(calibrate, "evaluate", interrupt_third)
    assert main(_args(tmp_path, data_csv, 4)) == 130
    assert "the same command continues it" in capsys.readouterr().err
    rows = _trials(tmp_path)
    assert [r["state"] for r in rows] == ["complete", "complete", "fail"]
    assert not (tmp_path / "best_kinematic.yaml").exists()
    monkeypatch.setattr(calibrate, "evaluate", real)
    assert main(_args(tmp_path, data_csv, 4)) == 0
    states = [r["state"] for r in _trials(tmp_path)]
    assert states.count("fail") == 1 and len(states) - 1 == 4


@pytest.mark.slow
def test_a_study_made_with_other_settings_is_refused(tmp_path, data_csv, capsys):
    assert main(_args(tmp_path, data_csv, 1)) == 0
    args = _args(tmp_path, data_csv, 2)
    args[args.index("goal_speed")] = "lidar_range"
    assert main(args) == 2
    assert "was made with other params" in capsys.readouterr().err


@pytest.mark.parametrize("extra, message", [
    (["--param", "wingspan"], "--param wingspan: not a fittable value"),
    (["--seeds", "0"], "--seeds 0: expected at least 1"),
    (["--timeout", "-1"], "--timeout -1: expected a positive number"),
])
def test_bad_options_exit_2_with_one_line(tmp_path, data_csv, capsys, extra, message):
    assert main([*_args(tmp_path, data_csv, 1), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_bad_data_file_names_file_and_line(tmp_path, capsys):
    bad = tmp_path / "cells.csv"
    bad.write_text("w1,w2,arrived,steps\n1,2,9,220\n1,x,9,220\n", encoding="utf-8")
    assert main(_args(tmp_path / "o", bad, 1)) == 2
    err = capsys.readouterr().err
    assert f"{bad}, line 3: expected columns w1, w2, arrived, steps" in err
    assert not (tmp_path / "o" / "study.db").exists()


def test_loss_terms_on_hand_made_runs():
    """Two listed cells and one zero, two seeds, worked out by hand."""
    cells = [KnownCell(1.0, 0.1, 4, 1000, "table 1"), KnownCell(9.0, 2.0, 1, 200, "table 2"),
             KnownCell(5.0, 5.0, 0, None, "zero")]

    def run(arrived, step, seed, rr=0):
        return {"arrived": arrived, "last_arrival_step": step, "seed": seed,
                "robot_robot_episodes": rr}

    runs = [[run(2, 900, 1), run(4, 1100, 2)],      # mean 3 vs 4; median steps 1000: err 0
            [run(1, 260, 1), run(0, None, 2)],      # mean 0.5 vs 1; steps 260: err 0.3
            [run(1, 300, 1), run(0, None, 2)]]      # zero cell with a mean of 0.5
    m = fit.measures(cells, runs)
    assert m["mae"] == pytest.approx((1 + 0.5) / 2)
    assert m["zero_mean"] == pytest.approx(0.5)
    assert m["steps_err"] == pytest.approx((0 + 0.3) / 2)
    assert m["recall"] == 1.0 and m["precision"] == pytest.approx(2 / 3)
    weights = {**fit.WEIGHTS, "claims_missed": 0.0}
    assert fit.loss(m, weights) == pytest.approx(0.75 + 0.5 + 0.15)
    assert fit.loss({**m, "zero_mean": math.nan}, weights) == pytest.approx(0.75 + 0.15)


def test_cells_in_worker_processes_give_the_same_runs():
    _, data, _ = read_yaml_file(SCENARIO)
    cells = [KnownCell(a, b, 0, None, "probe") for a, b in CELLS[:2]]
    one = fit.evaluate(data, SETS, cells, [1], jobs=1)
    two = fit.evaluate(data, SETS, cells, [1], jobs=2)
    assert one["rows"] == two["rows"] and one["rows"][0]["steps"] is not None


def test_measures_of_a_results_table_use_the_papers_known_cells():
    """Listed (1, 0.1): paper 3 robots in 5071 steps; (9.5, 2): 2 in 222; (5, 5) a zero of
    Table 2's region; (5, 0.5) unknown to the paper, so left out."""
    from reproduce_helpers import results

    df = results([(1.0, 0.1, 1, 3, 5071, 0, 0), (1.0, 0.1, 2, 1, 4563.9, 0, 0),
                  (9.5, 2.0, 1, 0, None, 0, 0), (9.5, 2.0, 2, 0, None, 0, 0),
                  (5.0, 5.0, 1, 1, 150, 0, 0), (5.0, 5.0, 2, 0, None, 0, 0),
                  (5.0, 0.5, 1, 9, 800, 0, 0), (5.0, 0.5, 2, 9, 800, 0, 0)])
    m = fit.results_measures(df)
    assert [(r["w1"], r["w2"]) for r in m["rows"]] == [(1.0, 0.1), (5.0, 5.0), (9.5, 2.0)]
    assert m["mae"] == pytest.approx((abs(2 - 3) + abs(0 - 2)) / 2)
    assert m["zero_mean"] == pytest.approx(0.5)
    assert m["recall"] == 0.5 and m["precision"] == pytest.approx(1 / 2)
    # median of 5071 and 4563.9 is 4817.45: |4817.45 − 5071| / 5071 = 0.05
    assert m["steps_err"] == pytest.approx(0.05)
    with pytest.raises(UsageError):
        fit.results_measures(df[(df[W1] == 5.0) & (df[W2] == 0.5)])
