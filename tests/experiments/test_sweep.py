"""Sweeps: value parsing, grids, results equal to single runs, parallel and Dask equal to
serial, kill -9 and Ctrl-C then resume, refusals.

Sweeps that stop halfway: every seed's start is checked before any run; a run that
fails at run time is a ``status=error`` row and the sweep goes on (serial, worker
processes, Dask); exit 1; ``--resume`` runs the failed ones again and the last row of
a run wins; files from before the status column; the column difference on resume."""

import csv
import importlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from swarmphys.cli import main
from swarmphys.core.physics.world import build_world, check_start, static_space
from swarmphys.core.simulation import Simulation
from swarmphys.errors import ScenarioError, UsageError
from swarmphys.experiments.results import read_results
from swarmphys.experiments.sweep import (
    SweepFailed,
    expand_grid,
    parse_values,
    plan_sweep,
    run_sweep,
    value_text,
)
from swarmphys.output.report import build_report, flat_metrics
from swarmphys.spec.behaviors import unregister_behavior
from swarmphys.spec.loading import load_scenario
from swarmphys.spec.seeding import generator

TINY = """\
name: tiny
seed: 5
dt: 0.1
max_steps: 60
arena: {size: [4.0, 3.0], walls: true}
robots:
  count: 4
  formation: {type: grid, center: [0.8, 1.5], spacing: 0.3, jitter: 0.05}
  radius: 0.1
  lidar: {rays: 12, range: 0.5, noise: 0.01}
obstacles:
  - {type: circle, center: [1.7, 1.5], radius: 0.2}
target: {center: [2.7, 1.5], radius: 0.5}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05}
  move_to_goal: {weight: 1.0, speed: 1.0}
"""
W1 = "behaviors.avoid_collision.weight"
W2 = "behaviors.move_to_goal.weight"
GRID = {W1: [0.5, 3.0], W2: [0.5, 1.0]}


def scenario_file(folder, text, name="tiny.yaml") -> str:
    path = folder / name
    path.write_text(text)
    return str(path)


@pytest.fixture
def tiny(tmp_path):
    return scenario_file(tmp_path, TINY)


def deterministic(df):
    return df.drop(columns="wall_time_s")


def cli(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "swarmphys", *args], capture_output=True,
                          text=True, timeout=timeout)


# --- values and grids ---------------------------------------------------------------------

def test_range_is_inclusive_and_drift_free():
    values = parse_values("0.1:10:0.1")
    assert len(values) == 100
    assert values == [k / 10 for k in range(1, 101)]  # k/10 is the float nearest to k tenths
    assert values[2] == 0.3 and value_text(values[2]) == "0.3"
    naive, x = [], 0.1
    for _ in range(3):
        naive.append(x)
        x += 0.1
    assert naive[2] != 0.3  # what accumulating would have given


def test_integer_ranges_lists_and_errors():
    assert parse_values("1:9:2") == [1, 3, 5, 7, 9]
    assert all(type(v) is int for v in parse_values("1:9:2"))
    assert parse_values("0:1:0.25") == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert parse_values("0.1,2,perpendicular,null") == [0.1, 2, "perpendicular", None]
    for bad in ("0.1:10", "1:0:1", "0:1:0", "a:b:c", "1,,2"):
        with pytest.raises(UsageError):
            parse_values(bad)


def test_expand_grid_every_combination_first_key_slowest():
    grid = expand_grid({"a": [1, 2], "b": ["x", "y", "z"]})
    assert grid == [{"a": 1, "b": "x"}, {"a": 1, "b": "y"}, {"a": 1, "b": "z"},
                    {"a": 2, "b": "x"}, {"a": 2, "b": "y"}, {"a": 2, "b": "z"}]


@pytest.mark.parametrize("value", [0.3, 1e-05, 10.0, 7, "repulsive", [6.0, 3.0], None, True])
def test_value_text_reads_back_exactly(value):
    assert yaml.safe_load(value_text(value)) == value


# --- results ------------------------------------------------------------------------------

@pytest.mark.slow
def test_sweep_rows_equal_single_runs(tiny, tmp_path):
    out = tmp_path / "r.csv"
    assert main(["sweep", tiny, "--param", f"{W1}=0.5,3", "--param", f"{W2}=0.5:1:0.5",
                 "--seeds", "2", "--jobs", "1", "--out", str(out), "--no-progress"]) == 0
    df = read_results(out)
    assert len(df) == 8
    assert list(df.columns[:3]) == [W1, W2, "seed"]
    assert sorted(set(df["seed"])) == [5, 6]  # seed k = the scenario's seed + k
    for i, row in df.iterrows():
        report = tmp_path / f"run{i}.json"
        assert main(["run", tiny, "--headless", "--quiet", "--set", f"{W1}={row[W1]}",
                     "--set", f"{W2}={row[W2]}", "--seed", str(row["seed"]),
                     "--report", str(report)]) == 0
        expected = flat_metrics(json.loads(report.read_text()))
        for key, value in expected.items():
            if key == "wall_time_s":
                continue
            got = row[key]
            if value is None:
                assert got != got, key  # NaN
            else:
                assert got == value, key
    assert df["arrived"].nunique() > 1  # the grid really changes the runs


@pytest.mark.slow
def test_jobs_2_equals_jobs_1(tiny, tmp_path):
    serial = run_sweep(tiny, GRID, seeds=2, jobs=1, out=tmp_path / "a.csv", progress=False)
    parallel = run_sweep(tiny, GRID, seeds=2, jobs=2, out=tmp_path / "b.csv", progress=False)
    a, b = read_results(serial), read_results(parallel)
    assert len(a) == 8
    assert deterministic(a).equals(deterministic(b))


@pytest.mark.slow
def test_dask_local_cluster_equals_serial(tiny, tmp_path, dask_scheduler):
    serial = read_results(run_sweep(tiny, GRID, jobs=1, out=tmp_path / "a.csv",
                                    progress=False))
    path = run_sweep(tiny, GRID, out=tmp_path / "b.csv", scheduler=dask_scheduler,
                     progress=False)
    assert deterministic(read_results(path)).equals(deterministic(serial))


def wait_for_rows(out, rows, seconds=60):
    """Until the results file ``out`` holds its header and ``rows`` rows, or ``seconds``."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not (out.exists()
                                               and out.read_text().count("\n") > rows):
        time.sleep(0.005)


def _start_and_stop(tiny, out, sig):
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmphys", "sweep", tiny, "--param", f"{W1}=0.5,1,3",
         "--param", f"{W2}=0.5,0.75,1", "--seeds", "6", "--jobs", "1", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_rows(out, 3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


RESUME_ARGS = ["--param", f"{W1}=0.5,1,3", "--param", f"{W2}=0.5,0.75,1", "--seeds", "6",
               "--jobs", "1", "--no-progress"]


@pytest.mark.slow
def test_kill_9_then_resume_gives_every_run_once(tiny, tmp_path):
    out = tmp_path / "r.csv"
    code, _ = _start_and_stop(tiny, out, signal.SIGKILL)
    assert code == -signal.SIGKILL
    lines = out.read_text().splitlines()
    assert 4 <= len(lines) < 55  # stopped part-way
    with open(out, "a") as fh:  # what a kill in the middle of a write would leave
        fh.write("0.5,0.5,5,60,max_ste")
    assert main(["sweep", tiny, *RESUME_ARGS, "--out", str(out), "--resume"]) == 0
    resumed = read_results(out)
    full = read_results(run_sweep(tiny, {W1: [0.5, 1, 3], W2: [0.5, 0.75, 1]}, seeds=6, jobs=1,
                                  out=tmp_path / "full.csv", progress=False))
    assert len(resumed) == 54
    assert not resumed.duplicated([W1, W2, "seed"]).any()
    assert deterministic(resumed).equals(deterministic(full))
    assert out.read_text().count("max_ste\n") == 0


@pytest.mark.slow
def test_ctrl_c_keeps_rows_and_prints_resume_command(tiny, tmp_path):
    out = tmp_path / "r.csv"
    code, err = _start_and_stop(tiny, out, signal.SIGINT)
    assert code == 130
    assert "--resume" in err and "swarmphys sweep" in err
    done = out.read_text().count("\n") - 1
    assert 3 <= done < 54
    assert main(["sweep", tiny, *RESUME_ARGS, "--out", str(out), "--resume"]) == 0
    assert len(read_results(out)) == 54


def test_resume_refuses_another_scenario_or_grid(tiny, tmp_path, capsys):
    out = tmp_path / "r.csv"
    base = ["sweep", tiny, "--param", f"{W1}=0.5,3", "--jobs", "1", "--no-progress",
            "--out", str(out)]
    assert main(base) == 0
    before = out.read_bytes()
    capsys.readouterr()
    assert main([*base, "--resume", "--set", "robots.max_speed=0.5"]) == 2
    assert "different scenario" in capsys.readouterr().err
    assert main(["sweep", tiny, "--param", f"{W1}=0.5,2", "--jobs", "1", "--out", str(out),
                 "--resume"]) == 2
    assert "not a run of this sweep" in capsys.readouterr().err
    assert main(["sweep", tiny, "--param", f"{W2}=0.5,3", "--jobs", "1", "--out", str(out),
                 "--resume"]) == 2
    assert "different grid" in capsys.readouterr().err
    assert main(base) == 2  # exists, no --resume
    assert out.read_bytes() == before
    assert main([*base, "--resume"]) == 0  # complete: nothing to run, nothing changed
    assert out.read_bytes() == before


def test_bad_params_exit_2_before_any_run(tiny, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["sweep", tiny, "--param", "behaviors.avoid_colision.weight=1,2",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--param behaviors.avoid_colision.weight" in err and "avoid_collision" in err
    assert main(["sweep", tiny, "--param", "robots.count=4,-1", "--out", str(out)]) == 2
    assert "robots.count" in capsys.readouterr().err
    assert main(["sweep", tiny, "--param", f"{W1}=1:0.5:0.1", "--out", str(out)]) == 2
    assert main(["sweep", tiny, "--param", "seed=1,2", "--out", str(out)]) == 2
    assert not out.exists()


def test_sweep_file(tiny, tmp_path):
    spec = tmp_path / "exp.yaml"
    spec.write_text(f"""\
sweep:
  scenario: {Path(tiny).name}
  params:
    robots.count: 3:4:1
    {W1}: [0.5, 3.0]
  seeds: 2
  set: {{max_steps: 20}}
""")
    df = read_results(run_sweep(str(spec), jobs=1, out=tmp_path / "r.csv", progress=False))
    assert len(df) == 8
    assert sorted(set(df["robots.count"])) == [3, 4]  # not YAML 1.1's base-60 3:4:1
    assert set(df["steps"]) <= set(range(1, 21))
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"sweep:\n  scenario: {Path(tiny).name}\n  parms: {{}}\n")
    assert main(["sweep", str(bad), "--out", str(tmp_path / "x.csv")]) == 2


@pytest.mark.slow
def test_plain_progress_lines_when_not_a_terminal(tiny, tmp_path):
    proc = cli("sweep", tiny, "--param", f"{W1}=0.5,3", "--jobs", "1", "--out",
               str(tmp_path / "r.csv"))
    assert proc.returncode == 0, proc.stderr
    assert "sweep: 2/2 runs (100%)" in proc.stderr
    assert "\r" not in proc.stderr
    assert os.path.exists(tmp_path / "r.csv")


def test_resume_leaves_a_foreign_file_untouched(tiny, tmp_path):
    out = tmp_path / "notes.csv"
    out.write_text("a,b\n1,2\n3,")  # no newline at the end: must not be cut
    before = out.read_bytes()
    assert main(["sweep", tiny, "--param", f"{W1}=0.5", "--out", str(out), "--resume"]) == 2
    assert out.read_bytes() == before
    out.write_text("half a line")
    before2 = out.read_bytes()
    assert main(["sweep", tiny, "--param", f"{W1}=0.5", "--out", str(out), "--resume"]) == 2
    assert out.read_bytes() == before2


def _children(pid):
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(entry))
    return kids


@pytest.mark.slow
@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_workers_exit_when_the_sweep_is_killed(tiny, tmp_path):
    out = tmp_path / "r.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmphys", "sweep", tiny, "--param", f"{W1}=0.5:3:0.5",
         "--param", f"{W2}=0.5:1:0.1", "--seeds", "4", "--jobs", "2", "--out", str(out),
         "--no-progress"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for_rows(out, 3)
    workers = _children(proc.pid)
    assert workers
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(os.path.exists(f"/proc/{w}") for w in workers):
        time.sleep(0.1)
    left = [w for w in workers if os.path.exists(f"/proc/{w}")
            and Path(f"/proc/{w}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not left


def test_a_file_with_only_the_header_is_started_again(tiny, tmp_path):
    out = tmp_path / "r.csv"
    run_sweep(tiny, {W1: [0.5, 3.0]}, jobs=1, out=out, progress=False)
    full = out.read_text()
    out.write_text(full.splitlines(keepends=True)[0])  # stopped before its first run
    run_sweep(tiny, {W1: [0.5, 3.0]}, jobs=1, out=out, progress=False)
    assert deterministic(read_results(out)).equals(deterministic(read_results_text(full, tmp_path)))


def read_results_text(text, tmp_path):
    path = tmp_path / "copy.csv"
    path.write_text(text)
    return read_results(path)


X = "behaviors.tripwire.x"
KIND = "behaviors.tripwire.kind"
# TINY without lidar noise, shorter, and with the behavior that fails runs
TRIPWIRED = (TINY.replace("max_steps: 60", "max_steps: 40").replace(", noise: 0.01", "")
             + "  tripwire: {x: 10.0}\n")
# robots start at x ≤ 1.15 m and head for x = 2.7 m: x = 1.3 trips every run, x = 10 none
TRIPWIRE_GRID = {X: [10.0, 1.3], KIND: ["nonfinite", "raise"]}
ARGS = ["--param", f"{X}=10.0,1.3", "--param", f"{KIND}=nonfinite,raise", "--seeds", "2",
        "--no-progress"]


@pytest.fixture
def tripwire():
    """The behavior that fails runs, registered for the tests of failing runs only (the
    registry is global: other tests, e.g. the JSON Schema's, must not see it)."""
    importlib.import_module("tripwire").register()
    yield
    unregister_behavior("tripwire")


@pytest.fixture
def tripwired(tmp_path, tripwire):
    return scenario_file(tmp_path, TRIPWIRED)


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


@pytest.fixture
def jittery(tmp_path):
    return scenario_file(tmp_path, JITTERY, "j.yaml")


def test_check_start_raises_exactly_when_building_the_world_does(jittery):
    sc = load_scenario(jittery)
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


def test_a_seed_whose_jitter_does_not_fit_exits_2_before_any_run(jittery, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["sweep", jittery, "--param", f"{W1}=0.5,1", "--seeds", "3",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith(f"error: {jittery}:8: robots.formation: robots 0 and 1 overlap")
    assert "seed 5" in err and "the only one of the seeds 3..5 that fails" in err
    assert not out.exists()
    assert main(["sweep", jittery, "--param", f"{W1}=0.5,1", "--seeds", "2",
                 "--out", str(out), "--jobs", "1", "--no-progress"]) == 0  # seeds 3, 4 fit


@pytest.mark.parametrize("command", [["validate"], ["run", "--headless", "--quiet"]])
def test_run_and_validate_name_the_formations_line_as_the_sweep_does(jittery, capsys,
                                                                      command):
    assert main([command[0], jittery, "--set", "seed=5", *command[1:]]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith(f"error: {jittery}:8: robots.formation: robots 0 and 1 overlap")


def test_a_grid_point_that_does_not_fit_with_some_seeds_is_named(tmp_path, capsys):
    path = scenario_file(tmp_path, JITTERY.replace("spacing: 0.21", "spacing: 0.3"), "j.yaml")
    out = tmp_path / "r.csv"
    assert main(["sweep", str(path), "--param", "robots.formation.spacing=0.3,0.21",
                 "--seeds", "6", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "3 of the 6 seeds 3..8 fail: 5, 6, 7" in err
    assert "grid point robots.formation.spacing=0.21" in err
    assert not out.exists()


# --- a run that fails is a row, and the sweep goes on --------------------------------------


def check_failed_sweep(tripwired, out):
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
            expected = single_run(tripwired, [f"{X}={r[X]}", f"{KIND}={r[KIND]}"], int(r["seed"]))
            assert r["steps"] == str(expected["steps"])
            assert r["mean_speed"] == repr(expected["mean_speed"])


def test_a_failing_run_is_an_error_row_and_the_sweep_goes_on(tripwired, tmp_path, capsys):
    out = tmp_path / "r.csv"
    assert main(["sweep", tripwired, *ARGS, "--jobs", "1", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "4 of 8 runs failed" in err and "--resume" in err
    check_failed_sweep(tripwired, out)


@pytest.mark.slow
def test_worker_processes_write_error_rows_too(tripwired, tmp_path):
    out = tmp_path / "r.csv"
    with pytest.raises(SweepFailed) as e:
        run_sweep(tripwired, TRIPWIRE_GRID, seeds=2, jobs=2, out=out, progress=False)
    assert (e.value.failed, e.value.total) == (4, 8)
    check_failed_sweep(tripwired, out)


@pytest.mark.slow
def test_dask_workers_write_error_rows_too(tripwired, tmp_path, dask_scheduler):
    out = tmp_path / "r.csv"
    with pytest.raises(SweepFailed):
        run_sweep(tripwired, TRIPWIRE_GRID, seeds=2, out=out, scheduler=dask_scheduler,
                  progress=False)
    check_failed_sweep(tripwired, out)


@pytest.mark.slow
def test_resume_runs_the_failed_ones_again_and_their_last_row_wins(tripwired, tmp_path,
                                                                  monkeypatch, capsys):
    out = tmp_path / "r.csv"
    resume = ["sweep", tripwired, *ARGS, "--jobs", "1", "--out", str(out), "--resume"]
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
    clean = read_results(run_sweep(tripwired, TRIPWIRE_GRID, seeds=2, jobs=1,
                                   out=tmp_path / "clean.csv", progress=False))
    assert len(df) == 8 and (df["status"] == "ok").all()
    assert df.drop(columns="wall_time_s").equals(clean.drop(columns="wall_time_s"))
    before = out.read_bytes()
    assert main(resume) == 0  # complete: nothing runs, nothing is written
    assert out.read_bytes() == before


def test_summarize_and_plot_leave_out_failed_runs(tripwired, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "r.csv"
    assert main(["sweep", tripwired, *ARGS, "--jobs", "1", "--out", str(out)]) == 1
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


def test_a_file_from_before_the_status_column_is_read_and_continued(tripwired, tmp_path, capsys):
    out = tmp_path / "old.csv"
    run_sweep(tripwired, {X: [10.0]}, seeds=2, jobs=1, out=out, progress=False)
    strip_columns(out, {"status", "error"})  # what an older swarmphys wrote
    old = out.read_text()
    df = read_results(out)
    assert len(df) == 2 and (df["status"] == "ok").all()
    # a bigger grid resumed on it: new runs in the file's own layout, a failure only reported
    assert main(["sweep", tripwired, "--param", f"{X}=10.0,1.3", "--seeds", "2", "--jobs", "1",
                 "--no-progress", "--out", str(out), "--resume"]) == 1
    assert "predates the status column" in capsys.readouterr().err
    assert out.read_text() == old  # both new runs failed: nothing written, nothing lost
    assert main(["summarize", str(out)]) == 0


def test_resume_says_which_columns_differ(tripwired, tmp_path, capsys):
    out = tmp_path / "r.csv"
    run_sweep(tripwired, {X: [10.0]}, jobs=1, out=out, progress=False)
    strip_columns(out, {"mean_speed"})  # as if written by another version
    before = out.read_bytes()
    assert main(["sweep", tripwired, "--param", f"{X}=10.0", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert "this sweep writes mean_speed, which the file lacks" in err
    assert "another swarmphys version" in err
    assert out.read_bytes() == before
    assert main(["sweep", tripwired, "--param", f"{W1}=1.0", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert f"the file sweeps {X}, this sweep sweeps {W1}" in err


@pytest.mark.slow
def test_sweep_file_scenario_with_a_plugin_behavior(tripwired, tmp_path):
    """The tripwire module reaches spawn workers by name, also through a sweep file."""
    spec = tmp_path / "exp.yaml"
    spec.write_text(yaml.safe_dump({"sweep": {"scenario": "tiny.yaml", "params": {X: [10.0]},
                                              "seeds": 2}}))
    df = read_results(run_sweep(str(spec), jobs=2, out=tmp_path / "r.csv", progress=False))
    assert len(df) == 2 and (df["status"] == "ok").all()


OFFICE = Path(__file__).resolve().parents[2] / "scenarios" / "office.yaml"
"""A scenario that names its map relative to its own folder."""


def _office_sweep(out: Path, *args: str):
    """``swarmphys sweep office.yaml ARGS`` of 3 steps a run: its rows."""
    assert main(["sweep", str(OFFICE), *args, "--max-steps", "3", "-o", str(out), "-q"]) == 0
    return read_results(out)


def _weights_hashes() -> list[str]:
    """The parent's own scenario hashes of the sweep of ``avoid_collision.weight`` 1, 2."""
    plan = plan_sweep(OFFICE, {"behaviors.avoid_collision.weight": [1, 2]},
                      overrides=["max_steps=3"])
    return [s.digest() for s in plan.scenarios]


def test_a_sweep_of_a_map_scenario_runs_from_any_folder(tmp_path, monkeypatch):
    """``office.yaml`` names its map relative to its own folder. The parent validates it
    against that folder; the workers, which have no file, once resolved it against the
    working folder, so every run of a sweep started elsewhere failed with "map file not
    found". Both runs now succeed, with the scenario hash the parent's own."""
    monkeypatch.chdir(tmp_path)
    rows = _office_sweep(tmp_path / "r.csv", "--param", "behaviors.avoid_collision.weight=1,2",
                         "--jobs", "1")
    assert list(rows["status"]) == ["ok", "ok"]
    assert list(rows["scenario_hash"]) == _weights_hashes()


def test_a_relative_map_given_on_the_command_line_runs_from_any_folder(tmp_path, monkeypatch):
    """A ``--param arena.map=...`` or ``--set arena.map=...`` path is relative to the
    scenario's folder, as the parent resolves it; the workers validate the texts with no
    file, and once resolved them against the working folder. Two spellings of the same
    map give the same scenario, and every run succeeds with the parent's hash."""
    monkeypatch.chdir(tmp_path)
    rows = _office_sweep(tmp_path / "p.csv", "--param",
                         "arena.map=maps/office.png,./maps/office.png", "--jobs", "2")
    assert list(rows["status"]) == ["ok", "ok"]
    assert rows["scenario_hash"].nunique() == 1
    rows = _office_sweep(tmp_path / "s.csv", "--set",
                         "arena={map: maps/office.png, resolution: 0.05}",
                         "--param", "behaviors.avoid_collision.weight=1,2", "--jobs", "1")
    assert list(rows["status"]) == ["ok", "ok"]
    assert list(rows["scenario_hash"]) == _weights_hashes()
