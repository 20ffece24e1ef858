"""``swarmphys calibrate`` on a small synthetic problem with a known answer, its
resumable study, Ctrl-C, and its bad-input paths; the loss of ``reproduce.fit``."""

from __future__ import annotations

import csv
import math
from pathlib import Path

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
CELLS = ((1.0, 2.0), (5.0, 2.5), (1.0, 3.0), (5.0, 3.0))
HOLD_OUT = "4:6,2.8:3.2"
"""The block of cells the synthetic fit keeps out: (5, 3), reported on beside the fit."""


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
            "--trials", str(trials), "--weights", "claims_missed_seeds=0", "--quiet", *extra]
    for s in [*SETS, f"behaviors.move_to_goal.speed={START_SPEED}"]:
        args += ["--set", s]
    return args


@pytest.fixture(scope="module")
def fitted(tmp_path_factory, data_csv):
    out = tmp_path_factory.mktemp("cal")
    assert main(_args(out, data_csv, 20, "--hold-out", HOLD_OUT)) == 0
    return out


@pytest.mark.slow  # its fixture runs a 20-trial calibrate study (24 s at load 7), as its siblings'
def test_the_held_out_block_is_kept_out_of_the_fit_and_reported(fitted):
    import optuna

    study = optuna.load_study(study_name="calibrate",
                              storage=f"sqlite:///{fitted / 'study.db'}")
    settings = study.user_attrs["settings"]
    assert [c[:2] for c in settings["cells"]] == [list(c) for c in CELLS[:3]]
    assert [c[:2] for c in settings["held_out"]] == [[5.0, 3.0]]
    report = (fitted / "fit_report.md").read_text(encoding="utf-8")
    row = next(line for line in report.splitlines() if "held-out cells, fresh seeds" in line)
    # the held-out cell at the recovered speed: every robot arrives, as in the data
    assert row.split("|")[6].strip() == "0"   # mae of the held-out block
    assert "Uncertainty:" in report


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
    # the loss's floor: the data is each cell's mean over 2 seeds, so a perfect model's
    # count matches it in 2 of 2 seeds, p = (2 + 0.1) / (2 + 1) (add-α, α = 0.1)
    floor = -math.log(2.1 / 3)
    excess = float(best_row["loss"]) - floor
    assert -1e-9 <= excess < 0.05
    far = [float(r["loss"]) - floor for r in rows
           if abs(float(r["goal_speed"]) - TRUE_SPEED) > 0.03]
    assert far and min(far) > 5 * max(excess, 0.01)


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


@pytest.mark.slow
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


def _three_cells():
    """Two listed cells and one zero, two seeds (the runs of the hand-made example)."""
    cells = [KnownCell(1.0, 0.1, 4, 1000, "table 1"), KnownCell(9.0, 2.0, 1, 200, "table 2"),
             KnownCell(5.0, 5.0, 0, None, "zero")]

    def run(arrived, step, seed):
        return {"arrived": arrived, "last_arrival_step": step, "seed": seed,
                "robot_robot_episodes": 0}

    return cells, [[run(2, 900, 1), run(4, 1100, 2)], [run(1, 260, 1), run(0, None, 2)],
                   [run(1, 300, 1), run(0, None, 2)]]


def test_score_loss_terms_on_hand_made_runs():
    """The same runs as above: every cell's count of the paper's value is 1 of 2 seeds,
    so p = (1 + 0.1) / (2 + 1) in each and the nll per cell is −log(1.1 / 3); fewer than
    18 of Table 2's cells are evaluated, so ρ's term is NaN (counts 0)."""
    cells, runs = _three_cells()
    m = fit.measures(cells, runs)
    assert m["nll"] == pytest.approx(-math.log(1.1 / 3))
    assert math.isnan(m["rho_term"])
    weights = {**fit.SCORE_WEIGHTS, "claims_missed_seeds": 0.0}
    assert fit.loss(m, weights) == pytest.approx(-math.log(1.1 / 3) + 0.15)


def test_rho_term_on_table_2():
    from swarmphys.experiments.reproduce.paper import TABLE_2

    cells = [KnownCell(r.w1, r.w2, r.arrived, r.steps, "table 2") for r in TABLE_2]

    def runs(steps_of):
        return [[{"arrived": 1, "last_arrival_step": steps_of(r), "seed": 1,
                  "robot_robot_episodes": 0}] for r in TABLE_2]

    paper = fit.measures(cells, runs(lambda r: r.steps))
    assert paper["rho"] == pytest.approx(-0.9719, abs=1e-4) and paper["rho_term"] == 0.0
    flat = fit.measures(cells, runs(lambda r: 180 + r.w2))  # steps grow with w2: ρ = 1
    assert flat["rho"] == pytest.approx(1.0)
    assert flat["rho_term"] == pytest.approx((1 - (-0.97)) / 2)   # scoring.PAPER_RHO
    none = fit.measures(cells, [[{"arrived": 0, "last_arrival_step": None, "seed": 1,
                                  "robot_robot_episodes": 0}] for _ in TABLE_2])
    assert none["rho_term"] == 1.0


def test_band_sample_is_stratified_and_fixed():
    from swarmphys.experiments.reproduce.paper import listed_cells

    cells = fit.band_sample(1000, 300)
    assert len(cells) == len(set(cells)) == 1000
    assert set(listed_cells()) <= set(cells)
    band = [c for c in cells if fit.in_block(c, fit.BAND)]
    assert sum(c.steps is None for c in band) == 300 and len(band) == 300 + 23
    assert fit.band_sample(1000, 300) == cells
    with pytest.raises(UsageError, match="the band has 633 known zeros"):
        fit.band_sample(2000, 700)
    with pytest.raises(UsageError, match="cannot hold"):
        fit.band_sample(100, 300)


def test_hold_out_blocks():
    cells = [KnownCell(9.5, 2.0, 2, 222, "table 2"), KnownCell(5.0, 2.5, 0, None, "z"),
             KnownCell(10.0, 2.6, 1, 174, "table 2")]
    fit_cells, held = fit.hold_out(cells, [fit.parse_block("9:10,2:2.6")])
    assert fit_cells == [cells[1]] and held == [cells[0], cells[2]]
    for bad in ("9:10", "10:9,2:3", "a:b,1:2"):
        with pytest.raises(UsageError, match=f"--hold-out {bad}: "):
            fit.parse_block(bad)


def test_parameter_uncertainty_from_the_trials():
    from swarmphys.experiments.reproduce import calibrate

    rows = [{"state": "complete", "loss": 1.00, "gain": 0.001},
            {"state": "complete", "loss": 1.05, "gain": 0.002},
            {"state": "complete", "loss": 1.30, "gain": 0.004},
            {"state": "pruned", "loss": 0.50, "gain": 0.009}]
    u = calibrate.best_ranges(rows, ["gain"], delta=0.1)
    assert u["trials"] == 2 and u["ranges"]["gain"] == (0.001, 0.002) and u["best"] == 1.0
    # bins of 0.001 over the complete trials' 0.001 … 0.004 (the pruned one is left out)
    prof = calibrate.loss_profile(rows, "gain", bins=3)
    assert [p["trials"] for p in prof] == [1, 1, 1]
    assert [p["loss"] for p in prof] == [1.0, 1.05, 1.3]
    prof = calibrate.loss_profile(rows + [{"state": "complete", "loss": 0.9, "gain": 0.0012}],
                                  "gain", bins=3)
    assert [p["trials"] for p in prof] == [2, 1, 1] and prof[0]["loss"] == 0.9
    assert calibrate.delta_for(1000) == pytest.approx(0.00192)


@pytest.mark.slow  # two worker processes run a study (28 s at load 7)
def test_jobs_run_trials_in_processes_sharing_one_journal_storage(tmp_path, data_csv):
    """``--jobs 2``: two processes run the study's trials on one journal file; the study
    ends with the trials asked (up to one more, still running when the count was met)."""
    import optuna

    journal = tmp_path / "study.log"
    assert main(_args(tmp_path / "o", data_csv, 6, "--jobs", "2", "--storage",
                      f"journal:{journal}")) == 0
    from swarmphys.experiments.reproduce.calibrate import storage_of

    study = optuna.load_study(study_name="calibrate",
                              storage=storage_of(f"journal:{journal}"))
    finished = [t for t in study.trials if t.state.name in ("COMPLETE", "PRUNED")]
    assert 6 <= len(finished) <= 7
    pids = {t.user_attrs.get("pid") for t in finished} - {None}
    assert len(pids) == 2
    assert len(_trials(tmp_path / "o")) == len(study.trials)


@pytest.mark.slow  # a Dask worker process starts and runs a study (≈ 20 s)
def test_a_dask_cluster_runs_the_trial_loops_on_one_journal_storage(tmp_path, data_csv,
                                                                     dask_scheduler):
    """``--scheduler``: the ``--jobs 2`` trial loops run as tasks on the cluster's worker
    process (not here), on one journal file, and the study ends with the trials asked
    (up to one more); the report phase then runs here."""
    import os

    import optuna
    from distributed import Client

    from swarmphys.experiments.reproduce.calibrate import storage_of

    journal = tmp_path / "study.log"
    assert main(_args(tmp_path / "o", data_csv, 6, "--jobs", "2", "--storage",
                      f"journal:{journal}", "--scheduler", dask_scheduler)) == 0
    with Client(dask_scheduler) as client:
        workers = set(client.run(os.getpid).values())
    study = optuna.load_study(study_name="calibrate",
                              storage=storage_of(f"journal:{journal}"))
    finished = [t for t in study.trials if t.state.name in ("COMPLETE", "PRUNED")]
    assert 6 <= len(finished) <= 7
    pids = {t.user_attrs.get("pid") for t in finished} - {None}
    assert pids == workers and os.getpid() not in pids
    assert len(_trials(tmp_path / "o")) == len(study.trials)
    assert (tmp_path / "o" / "fit_report.md").is_file()


def test_summed_loss_terms_on_hand_made_runs():
    """The same 3 cells and 2 seeds: each cell's nll is −log(1.1 / 3) = 1.00330, so with
    weights (1, 1, 5) the summed nll is 7 × 1.00330; the steps' term is (ln 1)² + (ln 1.3)²
    over 2 σ² = 0.02, i.e. 0.0688350 / 0.02 = 3.441750; Table 2 is not evaluated, so ρ's
    term is 0; a missed per-seed verdict costs −log(0.1 / (2 + 1)) = log 30."""
    cells, runs = _three_cells()
    m = fit.measures(cells, runs, weights=[1.0, 1.0, 5.0])
    assert m["nll_sum"] == pytest.approx(7 * 1.0033021088637848)
    assert fit.measures(cells, runs)["nll_sum"] == pytest.approx(3 * 1.0033021088637848)
    assert m["steps_nll"] == pytest.approx(3.441750, rel=1e-6)
    assert m["rho_nll"] == 0.0
    assert m["claims_nll"] == pytest.approx(m["claims_missed_count"] * math.log(30))
    weights = {**fit.SUMMED_WEIGHTS, "claims_nll": 0.0}
    assert fit.loss(m, weights) == pytest.approx(7 * 1.0033021088637848 + 3.441750)
    assert fit.LOSSES["summed"] is fit.SUMMED_WEIGHTS and fit.LOSSES["score"] == {
        "nll": 1.0, "steps_err": 1.0, "rho_term": 1.0, "claims_missed_seeds": 1.0}


def test_rho_nll_is_fishers_z_by_hand():
    """atanh(−0.8) = −1.098612, atanh(−0.97) = −2.092296: (0.993684)² × 17 / 2.12 = 7.9179
    over 20 cells; no ρ with Table 2 evaluated counts as ρ = 0 over 18 cells,
    2.092296² × 15 / 2.12 = 30.974; Table 2 not evaluated counts 0."""
    assert fit.rho_nll(-0.8, 20) == pytest.approx(7.9179, abs=1e-4)
    assert fit.rho_nll(math.nan, 5, 1.0) == pytest.approx(30.974, abs=1e-3)
    assert fit.rho_nll(math.nan, 0, math.nan) == 0.0
    assert fit.rho_nll(-0.97, 20) == pytest.approx(0.0)
    assert fit.claim_cost(3) == pytest.approx(math.log(4 / 0.1))


def test_region_weights_give_each_stratum_its_share():
    """The band sample of 1,000: the 39 listed cells weigh 1; the band's zeros are its
    41 × 16 = 656 cells less the Table 2 rows inside it, spread over the 300 drawn; the
    weights add up to the 8,290 known cells (less a held-out block's)."""
    from swarmphys.experiments.reproduce.paper import TABLE_2, known_cells

    cells = fit.band_sample(1000, 300)
    w = fit.region_weights(cells)
    listed_in_band = sum(1 for r in TABLE_2 if r.w1 >= 6 and r.w2 <= 3.5)
    for c, x in zip(cells, w):
        if c.steps is not None:
            assert x == 1.0
        elif fit.stratum(c) == "band":
            assert x == pytest.approx((656 - listed_in_band) / 300)
    assert sum(w) == pytest.approx(len(known_cells()) == 8290 and 8290)
    block = fit.parse_block("7.5:8.9,2:2.6")
    fitted, _ = fit.hold_out(cells, [block])
    inside = sum(1 for c in known_cells().values() if fit.in_block(c, block))
    assert inside == 15 * 7
    assert sum(fit.region_weights(fitted, [block])) == pytest.approx(8290 - inside)


def test_steps_nll_caps_a_cell_and_charges_a_listed_cell_never_reached():
    """Two listed cells: one 2 × the paper's steps ((ln 2)² / 0.02 = 24.0 > the cap), one
    where nobody arrives; each costs the cap (ln 1.5)² / 0.02 = 8.2201."""
    cells = [KnownCell(1.0, 0.1, 4, 1000, "table 1"), KnownCell(9.0, 2.0, 1, 200, "table 2")]
    runs = [[{"arrived": 2, "last_arrival_step": 2000, "seed": 1, "robot_robot_episodes": 0}],
            [{"arrived": 0, "last_arrival_step": None, "seed": 1, "robot_robot_episodes": 0}]]
    m = fit.measures(cells, runs)
    assert fit.STEPS_CAP == pytest.approx(8.2201, abs=1e-4)
    assert m["steps_nll"] == pytest.approx(2 * 8.2201, abs=1e-3)


def test_calibrate_weighs_the_summed_nll_only_on_the_papers_cells():
    cells = fit.band_sample(1000, 300)
    assert fit.loss_cell_weights(cells, fit.SUMMED_WEIGHTS) == fit.region_weights(cells)
    assert fit.loss_cell_weights(cells, fit.SCORE_WEIGHTS) is None
    data = [KnownCell(1.0, 0.1, 2, 900, "data"), *cells[1:]]   # not the paper's (1, 0.1)
    assert fit.loss_cell_weights(data, fit.SUMMED_WEIGHTS) is None


def _fake_evaluate(data, overrides, cells, seeds, *, jobs=1, after_seed=None, weights=None):
    """fit.evaluate's measures for runs where no robot arrives (no simulation)."""
    runs = [[{"arrived": 0, "last_arrival_step": None, "seed": s, "robot_robot_episodes": 0}
             for s in seeds] for _ in cells]
    return fit.measures(cells, runs, weights)


@pytest.mark.slow  # 0.3 s or more in a warm quick run (testing.md)
def test_the_default_params_fit_the_default_scenario(tmp_path, monkeypatch):
    """``swarmphys calibrate`` as the guide's first command: paper/square9 has one crash
    speed for every category, and the default params fit two of them apart."""
    from swarmphys.experiments.reproduce import calibrate as cal

    monkeypatch.setattr(cal, "evaluate", _fake_evaluate)
    assert main(["calibrate", "--out", str(tmp_path), "--cells", "zeros", "--zeros", "8",
                 "--seeds", "1", "--report-seeds", "1", "--trials", "1", "--quiet"]) == 0
    best = read_yaml_file(str(tmp_path / "best_kinematic.yaml"))[1]
    assert best["collisions"]["crash_speed"] == {"robot_robot": 0.001,
                                                 "robot_obstacle": 0.001,
                                                 "robot_wall": 0.001}


@pytest.mark.slow  # 0.3 s or more in a warm quick run (testing.md)
def test_the_report_weighs_the_summed_nll_as_the_trials_do(tmp_path, monkeypatch):
    """``--loss summed`` on the paper's cells: the fresh seeds' loss weighs ``nll_sum`` by
    :func:`.fit.region_weights` as the trials' loss does, so on the same runs the two are
    equal (unweighted, the fresh loss would be the plain sum, far below)."""
    from swarmphys.experiments.reproduce import calibrate as cal

    monkeypatch.setattr(cal, "evaluate", _fake_evaluate)
    got = {}
    real_write = cal.best_yaml
    monkeypatch.setattr(cal, "best_yaml",
                        lambda *a: (got.update(a[3]), real_write(*a))[1])
    assert main(["calibrate", "--out", str(tmp_path), "--loss", "summed", "--cells", "zeros",
                 "--zeros", "12", "--param", "gain", "--seeds", "1", "--report-seeds", "1",
                 "--trials", "1", "--quiet"]) == 0
    assert got["report_loss"] == pytest.approx(got["fit_loss"])
    cells = fit.paper_fit_cells(12)
    unweighted = fit.loss(_fake_evaluate({}, [], cells, [9]), fit.SUMMED_WEIGHTS)
    assert got["report_loss"] > unweighted + 100


def test_a_hold_out_is_taken_off_the_strata_totals_by_hand():
    """The band w1 6–10 × w2 2–3.5 has 41 × 16 = 656 known cells, 23 of them Table 2's
    listed rows, so 633 zeros; the block w1 7.5–8.9 × w2 2–2.6 holds 15 × 7 = 105 cells,
    3 listed, so 102 band zeros. Held out, each band zero of the sample left stands for
    (633 − 102) / (those left) cells, and the weights add up to 8 290 − 105."""
    from swarmphys.experiments.reproduce.paper import TABLE_2

    assert sum(1 for r in TABLE_2 if r.w1 >= 6 and r.w2 <= 3.5) == 23
    block = fit.parse_block("7.5:8.9,2:2.6")
    cells, held = fit.hold_out(fit.band_sample(1000, 300), [block])
    band = [c for c in cells if c.steps is None and c.w1 >= 6 - 1e-9 and 2 - 1e-9 <= c.w2
            <= 3.5 + 1e-9]
    assert len(band) == 300 - sum(1 for c in held if c.steps is None) == 253
    w = fit.loss_cell_weights(cells, fit.SUMMED_WEIGHTS, [block])
    by = dict(zip(((c.w1, c.w2) for c in cells), w))
    assert [by[(c.w1, c.w2)] for c in band] == pytest.approx([531 / 253] * 253)
    assert all(x == 1.0 for c, x in zip(cells, w) if c.steps is not None)
    assert sum(w) == pytest.approx(8290 - 105)
    # no hold-out: the weights are what they were (633 / 300 for a band zero)
    w0 = fit.loss_cell_weights(fit.band_sample(1000, 300), fit.SUMMED_WEIGHTS)
    assert w0 == fit.region_weights(fit.band_sample(1000, 300))
    assert any(x == pytest.approx(633 / 300) for x in w0)


@pytest.mark.slow  # a fake trial and report on 942 cells
def test_calibrate_hold_out_weighs_the_cells_as_the_band_fits_do(tmp_path, monkeypatch):
    """``calibrate --loss summed --hold-out`` with the band fits' two blocks on the same
    band sample: the trial's and the report's cell weights are ``band_fits``' own."""
    from swarmphys.experiments.reproduce import band_fits as bf
    from swarmphys.experiments.reproduce import calibrate as cal

    seen = []

    def fake(data, overrides, cells, seeds, *, jobs=1, after_seed=None, weights=None):
        seen.append((len(cells), weights))
        return _fake_evaluate(data, overrides, cells, seeds, jobs=jobs, weights=weights)

    monkeypatch.setattr(cal, "evaluate", fake)
    args = ["calibrate", "--out", str(tmp_path), "--loss", "summed", "--cells", "sample",
            "--param", "gain", "--seeds", "1", "--report-seeds", "1", "--trials", "1",
            "--quiet"]
    for b in bf.HOLD_OUT:
        args += ["--hold-out", b]
    assert main(args) == 0
    cells = bf.fit_cells()[0]
    want = bf.cell_weights(cells)
    fitted = [w for n, w in seen if n == len(cells)]
    assert len(fitted) == 2 and all(w == want for w in fitted)   # the trial, the report
    assert want != fit.region_weights(cells)   # without the blocks off: other weights


@pytest.mark.slow  # a few runs of a map scenario
def test_a_calibration_of_a_map_scenario_runs_from_any_folder(tmp_path, monkeypatch):
    """``office.yaml`` names its map relative to its own folder. ``calibrate`` validated
    it against that folder, then ran the trials' runs from the plain data, which resolved
    the map against the working folder: from anywhere else every trial failed with "map
    file not found". The data and the ``--set`` texts now carry the map absolute."""
    office = Path(__file__).resolve().parents[3] / "scenarios" / "office.yaml"
    cells = tmp_path / "cells.csv"
    cells.write_text("w1,w2,arrived,steps\n1.0,0.4,0,\n")
    monkeypatch.chdir(tmp_path)
    assert main(["calibrate", "--scenario", str(office), "--data", str(cells),
                 "--set", "arena.map=maps/office.png", "--param", "gain", "--max-steps", "3",
                 "--seeds", "1", "--report-seeds", "1", "--trials", "1", "--quiet",
                 "--out", str(tmp_path / "out")]) == 0
    best = read_yaml_file(str(tmp_path / "out" / "best_rigid.yaml"))[1]
    assert best["arena"]["map"] == str(office.parent / "maps" / "office.png")
