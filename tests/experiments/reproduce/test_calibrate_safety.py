"""``swarmphys calibrate`` never destroys an input or a foreign storage, and its bad
values, failed trials and Ctrl-C are one line each, never a traceback."""

from __future__ import annotations

import csv
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

pytest.importorskip("optuna")

SCENARIO = "paper/square9_kinematic"
QUICK = ["--param", "goal_speed", "--seeds", "1", "--report-seeds", "1", "--trials", "1",
         "--quiet", "--set", "max_steps=40"]


def one_line(err: str) -> bool:
    return "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.fixture
def cells(tmp_path):
    path = tmp_path / "cells.csv"
    path.write_text("w1,w2,arrived,steps\n1,2,9,220\n", encoding="utf-8")
    return path


def _optuna_db(path):
    """A real one-trial Optuna study in ``path``."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = optuna.create_study(storage=f"sqlite:///{path}", study_name="other")
    study.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=1)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["data", "scenario", "storage"])
def test_no_output_overwrites_an_input(cli, tmp_path, cells, which):
    """--data c1/trials.csv --out c1, --scenario it/best_rigid.yaml --out it (refining the
    last fit), --storage c3/trials.csv --out c3: each refused, the input byte for byte."""
    out = tmp_path / "out"
    out.mkdir()
    args = ["calibrate", "--out", out, "--data", cells, "--scenario", SCENARIO, *QUICK]
    if which == "data":
        victim = out / "trials.csv"
        victim.write_bytes(cells.read_bytes())
        args[args.index(cells)] = victim
        expected = f"--out {victim}: is the input --data {victim}"
    elif which == "scenario":
        from swarmphys.spec.catalog import resolve

        victim = out / "best_rigid.yaml"
        victim.write_bytes(open(resolve(SCENARIO), "rb").read())
        args[args.index(SCENARIO)] = victim
        expected = f"--out {victim}: is the input --scenario {victim}"
    else:
        victim = out / "trials.csv"
        _optuna_db(victim)
        args += ["--storage", victim]
        expected = f"--storage {victim}: is also the --out output {victim}"
    before = victim.read_bytes()
    code, stdout, err = cli(*args)
    assert code == 2 and expected in err and one_line(err), err
    assert victim.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == [victim.name]


def _foreign(tmp_path, kind):
    path = tmp_path / "mine.db"
    if kind == "sqlite":
        with sqlite3.connect(path) as db:
            db.execute("CREATE TABLE birds (name TEXT)")
            db.execute("INSERT INTO birds VALUES ('wren')")
        db.close()
        return path, "an SQLite database that is not an Optuna study (its tables: birds)"
    if kind == "random":
        path.write_bytes(os.urandom(3000))
        return path, "not an SQLite database"
    if kind == "truncated":
        _optuna_db(tmp_path / "whole.db")
        path.write_bytes((tmp_path / "whole.db").read_bytes()[:20000])
        return path, "a damaged or truncated SQLite file"
    if kind == "folder":
        path.mkdir()
        (path / "keep.txt").write_text("mine")
        return path, "is a folder"
    os.mkfifo(path)
    return path, "is a FIFO"


def _snapshot(folder):
    return {p.name: (p.read_bytes() if p.is_file() and not p.is_fifo() else None)
            for p in sorted(folder.rglob("*"))}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["sqlite", "random", "truncated", "folder", "fifo"])
def test_a_storage_that_is_not_an_optuna_study_is_left_untouched(cli, tmp_path, cells,
                                                                 kind):
    path, message = _foreign(tmp_path, kind)
    before = _snapshot(tmp_path)
    code, stdout, err = cli("calibrate", "--out", tmp_path / "out", "--data", cells,
                            "--scenario", SCENARIO, "--storage", path, *QUICK)
    assert code == 2 and f"--storage {path}: {message}" in err and one_line(err), err
    assert _snapshot(tmp_path) == before  # no byte changed, no journal or table added
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_an_optuna_study_in_storage_is_accepted(cli, tmp_path, cells):
    """The check refuses foreign files only: an existing study (another study name in it)
    and an empty file are storages Optuna can use."""
    path = tmp_path / "studies.db"
    _optuna_db(path)
    assert cli("calibrate", "--out", tmp_path / "o1", "--data", cells, "--scenario",
               SCENARIO, "--storage", path, *QUICK)[0] == 0
    import optuna

    names = {s.study_name for s in optuna.get_all_study_summaries(f"sqlite:///{path}")}
    assert names == {"other", "calibrate"}
    empty = tmp_path / "empty.db"
    empty.touch()
    assert cli("calibrate", "--out", tmp_path / "o2", "--data", cells, "--scenario",
               SCENARIO, "--storage", empty, *QUICK)[0] == 0


@pytest.mark.parametrize("extra, message", [
    (["--sampler-seed", "-1"], "--sampler-seed -1: expected an integer from 0 to 4294967295"),
    (["--sampler-seed", "5000000000"], "--sampler-seed 5000000000: expected an integer"),
    (["--set", "obstacles=[]", "--param", "obstacle_x"],
     "--param obstacle_x: sets obstacles.0.center.0, but obstacles has 0 entries"),
])
def test_impossible_settings_are_one_line_before_any_trial(cli, tmp_path, cells, extra,
                                                           message):
    code, stdout, err = cli("calibrate", "--out", tmp_path / "out", "--data", cells,
                            "--scenario", SCENARIO, *QUICK, *extra)
    assert code == 2 and message in err and one_line(err), err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_trial_with_an_invalid_scenario_fails_and_the_study_goes_on(cli, tmp_path, cells):
    """Robots of radius 0.2 need a spacing of 0.4 m: the start trial (the scenario's own
    spacing, 0.3) overlaps, so it fails with the reason, and the study runs its other
    trials and reports the best of them."""
    out = tmp_path / "out"
    code, stdout, err = cli("calibrate", "--out", out, "--data", cells, "--scenario",
                            SCENARIO, "--param", "spacing", "--seeds", "1",
                            "--report-seeds", "1", "--trials", "3", "--set", "max_steps=40",
                            "--set", "robots.radius=0.2", "--set",
                            "robots.formation.spacing=0.3")
    assert code == 0, err
    assert "Traceback" not in err
    with open(out / "trials.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3
    failed = [r for r in rows if r["state"] == "fail"]
    assert len(failed) >= 1 and float(failed[0]["spacing"]) < 0.4
    assert all("overlap at the start" in r["error"] for r in failed)
    assert all(float(r["spacing"]) >= 0.4 for r in rows if r["state"] == "complete")
    assert "fail, loss – (<scenario>: robots.formation: robots" in stdout
    assert (out / "best_kinematic.yaml").exists()


@pytest.mark.slow
@pytest.mark.parametrize("jobs", ["1", "2"])
def test_ctrl_c_is_one_clean_line(tmp_path, cells, jobs):
    """Ctrl-C as a terminal sends it (SIGINT to the whole process group: the command and
    its worker processes) while a trial runs: exit 130, one line on stderr, no
    traceback from the command, Optuna or a worker, and the finished trials written."""
    out = tmp_path / "out"
    env = {**os.environ, "SWARMPHYS_FIRST_RUN": "compile"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "swarmphys", "calibrate", "--out", str(out), "--data",
         str(cells), "--scenario", SCENARIO, "--param", "goal_speed", "--seeds", "3",
         "--report-seeds", "1", "--trials", "500", "--set", "max_steps=1000", "--jobs", jobs],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
        start_new_session=True)
    seen = []
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline:  # two trials finished: the third is running
        line = proc.stdout.readline()
        seen.append(line)
        if line.startswith("trial 1 ") or not line:
            break
    time.sleep(0.3)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, err = proc.communicate(timeout=120)
    lines = [ln for ln in err.splitlines() if not ln.startswith("compiling ")]
    assert proc.returncode == 130, (seen, err)
    assert "Traceback" not in err and len(lines) == 1, err
    assert lines[0].startswith("interrupted: the finished trials are kept in the study")
    with open(out / "trials.csv", encoding="utf-8") as fh:
        assert sum(r["state"] == "complete" for r in csv.DictReader(fh)) >= 2
