"""The command line: validate, schema, run and its output files (SPEC §3, §4)."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import jsonschema
import numpy as np
import pytest
import yaml
from scenario_helpers import small_yaml

from swarmphys.cli import main

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))

SMALL = small_yaml(80, obstacle=0.2)


# --- validate ------------------------------------------------------------------------


def test_validate_good_and_bad_files(cli, tmp_path, small):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SMALL.replace("count: 3", "count: three"))
    overlap = tmp_path / "overlap.yaml"
    overlap.write_text(SMALL.replace("end: [0.5, 1.4]", "end: [0.5, 0.7]"))
    code, out, err = cli("validate", small)
    assert (code, out.strip()) == (0, f"{small}: ok")
    code, out, err = cli("validate", small, bad, overlap, tmp_path / "nope.yaml")
    assert code == 2
    assert out.strip() == f"{small}: ok"
    assert f"{bad}:5: robots.count:" in err
    assert f"{overlap}:6: robots.formation: robots 0 and 1 overlap" in err
    assert "nope.yaml: file not found" in err
    assert "Traceback" not in err


def test_validate_with_overrides(cli, small):
    assert cli("validate", small, "--set", "robots.count=2")[0] == 0
    code, _, err = cli("validate", small, "--set", "robots.count=-1")
    assert code == 2 and "--set robots.count=-1: robots.count:" in err


@pytest.mark.slow
def test_validate_shipped_scenarios(cli):
    code, out, _ = cli("validate", *SHIPPED)
    assert code == 0 and out.count(": ok") == len(SHIPPED)


# --- schema ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def schema():
    proc = subprocess.run([sys.executable, "-m", "swarmphys", "schema"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    jsonschema.Draft202012Validator.check_schema(s)
    return s


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_scenarios_match_the_schema(schema, path):
    jsonschema.validate(yaml.safe_load(path.read_text()), schema)


@pytest.mark.slow
@pytest.mark.parametrize("edit", [
    lambda d: d["robots"].update(cuont=3),
    lambda d: d.update(extra=1),
    lambda d: d["behaviors"].update(move_to_gaol={"weight": 1}),
    lambda d: d["behaviors"]["avoid_collision"].update(gian=1),
    lambda d: d["robots"].update(count="three"),
    lambda d: d["robots"].update(count=-1),
    lambda d: d["robots"]["formation"].update(type="hexagon"),
    lambda d: d["target"].update(on_arrival="vanish"),
    lambda d: d["obstacles"][0].update(radios=0.2),
])
def test_schema_refuses_what_loading_refuses(schema, edit):
    data = yaml.safe_load(SMALL)
    jsonschema.validate(data, schema)
    edit(data)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(data, schema)


@pytest.mark.slow
def test_schema_output_file(cli, tmp_path, schema):
    out = tmp_path / "schema.json"
    assert cli("schema", "-o", out)[0] == 0
    assert json.loads(out.read_text()) == schema


def test_shipped_schema_file_is_current(schema):
    # the scenarios point their YAML language server at docs/scenario.schema.json
    shipped = json.loads((ROOT / "docs/scenario.schema.json").read_text())
    assert shipped == schema, "regenerate: swarmphys schema -o docs/scenario.schema.json"


# --- run ----------------------------------------------------------------------------------

SPEC_REPORT_FIELDS = [
    "scenario", "scenario_hash", "seed", "swarmphys_version", "pymunk_version", "weights",
    "steps", "end_reason", "robots", "arrival_steps", "first_arrival_step",
    "last_arrival_step", "collisions", "crashes", "min_robot_separation", "mean_speed",
    "wall_time_s", "steps_per_second"]


@pytest.mark.slow
def test_run_writes_report_events_and_trajectory(cli, tmp_path, small):
    rep, ev, tr = tmp_path / "r.json", tmp_path / "e.csv", tmp_path / "t.npz"
    code, out, err = cli("run", small, "--headless", "--report", rep, "--events", ev,
                         "--trajectory", tr, "--set", "robots.elasticity=0.5", "--seed", "7")
    assert code == 0, err
    r = json.loads(rep.read_text())
    for k in SPEC_REPORT_FIELDS:
        assert k in r, k
    assert set(r["robots"]) >= {"count", "arrived", "crashed", "failed"}
    assert set(r["collisions"]) == {"robot_robot", "robot_obstacle", "robot_wall"}
    for c in r["collisions"].values():
        assert set(c) == {"events", "episodes"}
    assert r["scenario"] == "small" and r["seed"] == 7
    assert r["weights"] == {"avoid_collision": 1.0, "move_to_goal": 0.5}
    assert len(r["arrival_steps"]) == 3 == r["robots"]["count"]
    assert r["steps"] > 0 and r["steps_per_second"] > 0
    # the events file has one row per event of the report
    assert ev.read_text().split("\n", 1)[0].split(",")[:4] == ["step", "category", "robot",
                                                                 "other"]
    rows = list(csv.DictReader(ev.open(newline="")))
    collisions = [row for row in rows if row["category"] in r["collisions"]]
    assert len(collisions) == sum(c["events"] for c in r["collisions"].values())
    with np.load(tr) as z:
        assert z["positions"].shape == (r["steps"] + 1, 3, 2)
        assert z["status"].shape == (r["steps"] + 1, 3)
        assert json.loads(str(z["scenario"]))["robots"]["elasticity"] == 0.5
        np.testing.assert_allclose(z["positions"][0], [[0.5, 0.6], [0.5, 1.0], [0.5, 1.4]])
    # the summary table
    for words in ("robots", "arrived", "crashed", "last arrival", "robot-robot collisions",
                  "robot-obstacle collisions", "robot-wall collisions", "steps/s"):
        assert words in out


@pytest.mark.slow
def test_summary_counts_match_the_report(cli, tmp_path, small):
    rep = tmp_path / "r.json"
    code, out, _ = cli("run", small, "--headless", "--report", rep)
    r = json.loads(rep.read_text())
    rb = r["robots"]
    assert f"{rb['count']}: {rb['arrived']} arrived, {rb['crashed']} crashed" in out
    last = r["last_arrival_step"]
    assert ("last arrival  -" in out) if last is None else (f"step {last}" in out)


def test_run_without_display_says_it_runs_headless(cli, monkeypatch, small):
    for var in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    code, out, err = cli("run", small, "--quiet")
    assert code == 0
    assert len([ln for ln in err.splitlines() if "headless" in ln]) == 1


@pytest.mark.parametrize("option", ["--report", "--events", "--trajectory"])
def test_unwritable_output_fails_before_running(cli, tmp_path, small, option):
    old = tmp_path / "old.json"
    old.write_text("earlier report\n")
    bad = tmp_path / "no" / "such" / "folder" / "out"
    code, out, err = cli("run", small, "--headless", "--report", old, option, bad)
    assert code == 2 and "does not exist" in err and "Traceback" not in err
    assert old.read_text() == "earlier report\n"                # nothing clobbered
    assert out == ""                                            # nothing ran


def test_output_path_that_is_a_directory(cli, tmp_path, small):
    code, _, err = cli("run", small, "--headless", "--events", tmp_path)
    assert code == 2 and "is a directory" in err


def test_bad_scenario_and_usage_exit_2(cli, tmp_path, small):
    bad = tmp_path / "bad.yaml"
    bad.write_text(SMALL.replace("max_steps: 80", "max_steps: 80\nmax_steps: 90"))
    code, _, err = cli("run", bad, "--headless")
    assert code == 2 and f"{bad}:14:" in err and "duplicate key 'max_steps'" in err
    code, _, err = cli("run", small, "--headless", "--lidar", "nope")
    assert code == 2 and "--lidar nope" in err
    code, _, err = cli("run", small, "--headless", "--set", "robots.count=x")
    assert code == 2 and "robots.count" in err
    with pytest.raises(SystemExit) as info:
        main(["run", str(small), "--seed", "x"])
    assert info.value.code == 2


def test_run_world_errors_name_the_file_or_the_set(cli, tmp_path, small):
    overlap = tmp_path / "overlap.yaml"
    overlap.write_text(SMALL.replace("end: [0.5, 1.4]", "end: [0.5, 0.7]"))
    code, _, err = cli("run", overlap, "--headless")
    assert code == 2 and f"{overlap}:6: robots.formation: robots 0 and 1 overlap" in err
    code, _, err = cli("run", small, "--headless", "--set",
                       "robots.formation.end=[0.5, 0.7]")
    assert code == 2 and err.startswith("error: --set robots.formation.end=[0.5, 0.7]: "
                                        "robots.formation: robots 0 and 1 overlap"), err


def test_help_for_every_command():
    from swarmphys.cli import COMMANDS

    for cmd in ["", *COMMANDS]:
        with pytest.raises(SystemExit) as info:
            main([cmd, "--help"] if cmd else ["--help"])
        assert info.value.code == 0


@pytest.mark.slow
def test_subprocess_bad_inputs_exit_2_without_traceback(tmp_path):
    cases = {
        "python tag": "name: !!python/object/apply:os.system ['true']\n",
        "syntax": "robots: {count: 2\n",
        "unknown key": "robotz: {}\n",
    }
    for what, text in cases.items():
        p = tmp_path / "s.yaml"
        p.write_text(text)
        proc = subprocess.run([sys.executable, "-m", "swarmphys", "run", str(p), "--headless"],
                              capture_output=True, text=True, timeout=60,
                              env={**os.environ, "SDL_VIDEODRIVER": "dummy"})
        assert proc.returncode == 2, what
        assert "Traceback" not in proc.stderr and str(p) in proc.stderr, what
        assert proc.stderr.count("\n") <= 3, (what, proc.stderr)


def _bad_files():
    from bad_scenarios import BAD, GOOD

    for case, ((old, new), key, line, _) in sorted(BAD.items()):
        yield case, GOOD.replace(old, new, 1), f":{line}: {key}:"
    yield "outside the arena", GOOD.replace("start: [1.0, 1.0]", "start: [5.0, 1.0]"), \
        ":5: robots.formation: robot 0"
    yield "overlapping formation", GOOD.replace("end: [1.5, 1.0]", "end: [1.1, 1.0]"), \
        ":5: robots.formation: robots 0 and 1 overlap"
    yield "syntax", "robots: {count: 2\n", ":2: YAML error"
    yield "python tag", "seed: !!python/object/apply:os.getpid []\n", ":1: YAML error"
    yield "duplicate key", "seed: 1\nseed: 2\n", ":2: YAML error: duplicate key 'seed'"


@pytest.mark.parametrize("command", ["run", "validate"])
@pytest.mark.parametrize("case, text, where", list(_bad_files()), ids=lambda x: str(x)[:30])
def test_every_bad_file_exits_2_naming_line_or_key(cli, tmp_path, command, case, text,
                                                   where):
    p = tmp_path / "s.yaml"
    p.write_text(text)
    code, out, err = cli(command, p, *(["--headless"] if command == "run" else []))
    assert code == 2, case
    assert f"{p}{where}" in err, err
    assert "Traceback" not in err and out == ""


@pytest.mark.slow
def test_the_summary_of_a_run_of_groups_has_a_line_per_group(cli, tmp_path):
    report = tmp_path / "r.json"
    rc, out, _ = cli("run", "groups", "--headless", "--report", str(report))
    r = json.loads(report.read_text())
    assert rc == 0
    for name, g in r["groups"].items():
        b = g["robots"]
        assert f"group {name}" in out and \
            f"{b['count']}: {b['arrived']} arrived, {b['crashed']} crashed" in out
    n = r["collisions_between_groups"]
    assert f"between groups             {n['events']} events" in out


def test_run_refuses_an_output_on_the_scenarios_map(cli, tmp_path):
    """The map image a scenario names is an input too: ``--report`` on it is refused
    (exit 2, one line naming arena.map) and the image keeps its bytes."""
    import shutil

    from swarmphys.spec.catalog import builtin_path

    src = builtin_path("office")
    shutil.copy(src, tmp_path / "office.yaml")
    (tmp_path / "maps").mkdir()
    image = tmp_path / "maps" / "office.png"
    shutil.copy(src.parent / "maps" / "office.png", image)
    before = image.read_bytes()
    code, _, err = cli("run", tmp_path / "office.yaml", "--headless", "--set", "max_steps=1",
                       "--report", image)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "is the input arena.map" in err
    assert image.read_bytes() == before
