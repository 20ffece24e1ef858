"""Sweeps that stop halfway: every seed's start is checked before any run; a run that
fails at run time is a ``status=error`` row and the sweep goes on (serial, worker
processes, Dask); exit 1; ``--resume`` runs the failed ones again and the last row of
a run wins; files from before the status column; the column difference on resume."""

import csv
import importlib
import io
import re

import pytest
import yaml

from swarmphys.cli import main
from swarmphys.core.simulation import Simulation
from swarmphys.core.world import build_world, check_start, static_space
from swarmphys.errors import ScenarioError
from swarmphys.experiments.results import read_results
from swarmphys.experiments.sweep import SweepFailed, run_sweep
from swarmphys.output.report import build_report, flat_metrics
from swarmphys.spec.behaviors import unregister_behavior
from swarmphys.spec.loading import load_scenario
from swarmphys.spec.seeding import generator

W1 = "behaviors.avoid_collision.weight"
X = "behaviors.tripwire.x"
KIND = "behaviors.tripwire.kind"
TINY = """\
name: tiny
seed: 5
dt: 0.1
max_steps: 40
arena: {size: [4.0, 3.0], walls: true}
robots:
  count: 4
  formation: {type: grid, center: [0.8, 1.5], spacing: 0.3, jitter: 0.05}
  radius: 0.1
  lidar: {rays: 12, range: 0.5}
obstacles:
  - {type: circle, center: [1.7, 1.5], radius: 0.2}
target: {center: [2.7, 1.5], radius: 0.5}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05}
  move_to_goal: {weight: 1.0, speed: 1.0}
  tripwire: {x: 10.0}
"""
# robots start at x ≤ 1.15 m and head for x = 2.7 m: x = 1.3 trips every run, x = 10 none
GRID = {X: [10.0, 1.3], KIND: ["nonfinite", "raise"]}
ARGS = ["--param", f"{X}=10.0,1.3", "--param", f"{KIND}=nonfinite,raise", "--seeds", "2",
        "--no-progress"]


@pytest.fixture(autouse=True)
def tripwire():
    """The behavior that fails runs, registered for this module's tests only (the
    registry is global: other tests, e.g. the JSON Schema's, must not see it)."""
    importlib.import_module("tripwire").register()
    yield
    unregister_behavior("tripwire")


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(TINY)
    return str(path)


def rows_of(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def single_run(scenario, sets, seed):
    sim = Simulation(load_scenario(scenario, sets, seed=seed)).run()
    return flat_metrics(build_report(sim))


# --- every (point, seed) checked before the first run -------------------------------------


JITTERY = """\
name: jittery
seed: 3
dt: 0.1
max_steps: 20
arena: {size: [4.0, 3.0], walls: true}
robots:
  count: 4
  formation: {type: grid, center: [0.8, 1.5], spacing: 0.21, jitter: 0.02}
  radius: 0.1
target: {center: [2.7, 1.5], radius: 0.5}
"""
# with this jitter the start fits with seeds 3 and 4, and not with 5 (robots 0 and 1 overlap)


def test_check_start_raises_exactly_when_building_the_world_does(tmp_path):
    path = tmp_path / "j.yaml"
    path.write_text(JITTERY)
    sc = load_scenario(path)
    space = static_space(sc)
    outcomes = []
    for seed in range(30):
        try:
            build_world(sc, generator(seed, "formation"))
            built = None
        except ScenarioError as e:
            built = e.message
        try:
            check_start(sc, generator(seed, "formation"), space)
            checked = None
        except ScenarioError as e:
            checked = e.message
        assert checked == built, seed
        outcomes.append(built is None)
    assert outcomes[3:6] == [True, True, False]
    assert any(outcomes) and not all(outcomes)


def test_a_seed_whose_jitter_does_not_fit_exits_2_before_any_run(tmp_path, capsys):
    path = tmp_path / "j.yaml"
    path.write_text(JITTERY)
    out = tmp_path / "r.csv"
    assert main(["sweep", str(path), "--param", f"{W1}=0.5,1", "--seeds", "3",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith(f"error: {path}:8: robots.formation: robots 0 and 1 overlap")
    assert "seed 5" in err and "the only one of the seeds 3..5 that fails" in err
    assert not out.exists()
    assert main(["sweep", str(path), "--param", f"{W1}=0.5,1", "--seeds", "2",
                 "--out", str(out), "--jobs", "1", "--no-progress"]) == 0  # seeds 3, 4 fit


@pytest.mark.parametrize("command", [["validate"], ["run", "--headless", "--quiet"]])
def test_run_and_validate_name_the_formations_line_as_the_sweep_does(tmp_path, capsys,
                                                                      command):
    path = tmp_path / "j.yaml"
    path.write_text(JITTERY)
    assert main([command[0], str(path), "--set", "seed=5", *command[1:]]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith(f"error: {path}:8: robots.formation: robots 0 and 1 overlap")


def test_a_grid_point_that_does_not_fit_with_some_seeds_is_named(tmp_path, capsys):
    path = tmp_path / "j.yaml"
    path.write_text(JITTERY.replace("spacing: 0.21", "spacing: 0.3"))
    out = tmp_path / "r.csv"
    assert main(["sweep", str(path), "--param", "robots.formation.spacing=0.3,0.21",
                 "--seeds", "6", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "3 of the 6 seeds 3..8 fail: 5, 6, 7" in err
    assert "grid point robots.formation.spacing=0.21" in err
    assert not out.exists()


# --- a run that fails is a row, and the sweep goes on --------------------------------------


def check_failed_sweep(tiny, out):
    rows = rows_of(out)
    assert len(rows) == 8  # every run has its row
    failed = [r for r in rows if r["status"] == "error"]
    assert {(r[X], r[KIND], r["seed"]) for r in failed} == {
        ("1.3", kind, seed) for kind in ("nonfinite", "raise") for seed in ("5", "6")}
    for r in failed:
        assert r["steps"] == "" and r["arrived"] == ""
        assert r["scenario_hash"] and r["swarmphys_version"]
        if r[KIND] == "nonfinite":
            assert re.fullmatch(r"SimulationError: step \d+: robot \d+: behavior 'tripwire' "
                                r"returned a non-finite velocity \(nan, nan\)", r["error"])
        else:
            assert r["error"].startswith("RuntimeError: tripwire at x = 1.3 m crossed (at "
                                         "tripwire.py:")
    for r in rows:
        if r["status"] == "ok":
            assert r["error"] == ""
            expected = single_run(tiny, [f"{X}={r[X]}", f"{KIND}={r[KIND]}"], int(r["seed"]))
            assert r["steps"] == str(expected["steps"])
            assert r["mean_speed"] == repr(expected["mean_speed"])


def test_a_failing_run_is_an_error_row_and_the_sweep_goes_on(tiny, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["sweep", tiny, *ARGS, "--jobs", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "4 of 8 runs failed" in err and "--resume" in err
    check_failed_sweep(tiny, out)


def test_worker_processes_write_error_rows_too(tiny, tmp_path):
    out = tmp_path / "r.csv"
    with pytest.raises(SweepFailed) as e:
        run_sweep(tiny, GRID, seeds=2, jobs=2, out=out, progress=False)
    assert (e.value.failed, e.value.total) == (4, 8)
    check_failed_sweep(tiny, out)


def test_dask_workers_write_error_rows_too(tiny, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "r.csv"
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        with pytest.raises(SweepFailed):
            run_sweep(tiny, GRID, seeds=2, out=out, scheduler=cluster.scheduler_address,
                      progress=False)
    check_failed_sweep(tiny, out)


def test_resume_runs_the_failed_ones_again_and_their_last_row_wins(tiny, tmp_path,
                                                                  monkeypatch, capsys):
    out = tmp_path / "r.csv"
    resume = ["sweep", tiny, *ARGS, "--jobs", "1", "--out", str(out), "--resume"]
    assert main(resume[:-1]) == 1
    assert main(resume) == 1  # not fixed: they fail again, each gets a second error row
    rows = rows_of(out)
    assert len(rows) == 12 and sum(r["status"] == "error" for r in rows) == 8
    df = read_results(out)
    assert len(df) == 8 and (df["status"] == "error").sum() == 4
    monkeypatch.setenv("TRIPWIRE_DISARMED", "1")  # the cause is fixed
    capsys.readouterr()
    assert main(resume) == 0
    rows = rows_of(out)
    assert len(rows) == 16  # appended: the journal keeps the error rows
    assert [r["status"] for r in rows[-4:]] == ["ok"] * 4
    df = read_results(out)
    clean = read_results(run_sweep(tiny, GRID, seeds=2, jobs=1, out=tmp_path / "clean.csv",
                                   progress=False))
    assert len(df) == 8 and (df["status"] == "ok").all()
    assert df.drop(columns="wall_time_s").equals(clean.drop(columns="wall_time_s"))
    before = out.read_bytes()
    assert main(resume) == 0  # complete: nothing runs, nothing is written
    assert out.read_bytes() == before


def test_summarize_and_plot_leave_out_failed_runs(tiny, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "r.csv"
    assert main(["sweep", tiny, *ARGS, "--jobs", "1", "--out", str(out)]) == 1
    capsys.readouterr()
    assert main(["summarize", str(out), "--metrics", "steps", "--csv"]) == 0
    captured = capsys.readouterr()
    assert "4 failed runs (status=error)" in captured.err
    table = list(csv.DictReader(io.StringIO(captured.out)))
    assert [(r[X], r[KIND], r["runs"]) for r in table] == [
        ("10.0", "nonfinite", "2"), ("10.0", "raise", "2")]
    assert main(["plot", str(out), "--x", X, "--y", "steps", "-o",
                 str(tmp_path / "f.png")]) == 0
    assert "4 failed runs" in capsys.readouterr().err


# --- files from before the status column, and the column difference ------------------------


def strip_columns(path, drop):
    rows = list(csv.reader(open(path, newline="")))
    keep = [i for i, c in enumerate(rows[0]) if c not in drop]
    with open(path, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows([[r[i] for i in keep] for r in rows])


def test_a_file_from_before_the_status_column_is_read_and_continued(tiny, tmp_path, capsys):
    out = tmp_path / "old.csv"
    run_sweep(tiny, {X: [10.0]}, seeds=2, jobs=1, out=out, progress=False)
    strip_columns(out, {"status", "error"})  # what an older swarmphys wrote
    old = out.read_text()
    df = read_results(out)
    assert len(df) == 2 and (df["status"] == "ok").all()
    # a bigger grid resumed on it: new runs in the file's own layout, a failure only reported
    assert main(["sweep", tiny, "--param", f"{X}=10.0,1.3", "--seeds", "2", "--jobs", "1",
                 "--no-progress", "--out", str(out), "--resume"]) == 1
    assert "predates the status column" in capsys.readouterr().err
    assert out.read_text() == old  # both new runs failed: nothing written, nothing lost
    assert main(["summarize", str(out)]) == 0


def test_resume_says_which_columns_differ(tiny, tmp_path, capsys):
    out = tmp_path / "r.csv"
    run_sweep(tiny, {X: [10.0]}, jobs=1, out=out, progress=False)
    strip_columns(out, {"mean_speed"})  # as if written by another version
    before = out.read_bytes()
    assert main(["sweep", tiny, "--param", f"{X}=10.0", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert "this sweep writes mean_speed, which the file lacks" in err
    assert "another swarmphys version" in err
    assert out.read_bytes() == before
    assert main(["sweep", tiny, "--param", f"{W1}=1.0", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"the file sweeps {X}, this sweep sweeps {W1}" in err


def test_sweep_file_scenario_with_a_plugin_behavior(tiny, tmp_path):
    """The tripwire module reaches spawn workers by name, also through a sweep file."""
    spec = tmp_path / "exp.yaml"
    spec.write_text(yaml.safe_dump({"sweep": {"scenario": "tiny.yaml", "params": {X: [10.0]},
                                              "seeds": 2}}))
    df = read_results(run_sweep(str(spec), jobs=2, out=tmp_path / "r.csv", progress=False))
    assert len(df) == 2 and (df["status"] == "ok").all()
