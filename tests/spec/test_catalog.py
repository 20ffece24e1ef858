"""Built-in scenarios: shipped in the package, named wherever a file is accepted, listed by
``swarmphys scenarios`` (SPEC §5)."""

import fnmatch
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml

from swarmphys.output.report import TIMING_FIELDS
from swarmphys.spec import catalog

ROOT = Path(__file__).resolve().parents[2]
PACKAGE_SCENARIOS = ROOT / "swarmphys" / "scenarios"
EXPECTED = ["corridor", "crowd100", "crowd1000", "crowd10000", "crowd1000_unicycle",
            "groups", "leader_failure/physical", "leader_failure/virtual", "office",
            "paper/calibrated_kinematic", "paper/calibrated_rigid", "paper/square9",
            "paper/square9_differential", "paper/square9_differential_front180",
            "paper/square9_kinematic", "paper/square9_unicycle",
            "square9"]


def report_without_timing(path: Path) -> dict:
    r = json.loads(path.read_text())
    for k in TIMING_FIELDS:
        r.pop(k)
    return r


def test_the_builtins_are_the_package_files_and_the_checkout_links_to_them():
    on_disk = sorted(str(p.relative_to(PACKAGE_SCENARIOS).with_suffix("").as_posix())
                     for p in PACKAGE_SCENARIOS.rglob("*.yaml"))
    assert catalog.names() == on_disk == EXPECTED
    assert catalog.folder().resolve() == PACKAGE_SCENARIOS.resolve()
    assert (ROOT / "scenarios").resolve() == PACKAGE_SCENARIOS.resolve()


def test_package_data_ships_every_builtin():
    tomllib = pytest.importorskip("tomllib")
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    globs = config["tool"]["setuptools"]["package-data"]["swarmphys"]
    for name in EXPECTED:
        rel = f"scenarios/{name}.yaml"
        assert any(fnmatch.fnmatch(rel, g) and rel.count("/") == g.count("/") for g in globs), rel


def test_a_name_runs_the_builtin_from_any_folder(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    by_path, by_name = tmp_path / "by_path.json", tmp_path / "by_name.json"
    assert cli("run", ROOT / "scenarios" / "corridor.yaml", "--headless", "--quiet",
               "--report", by_path)[0] == 0
    assert cli("run", "corridor", "--headless", "--quiet", "--report", by_name)[0] == 0
    assert report_without_timing(by_name) == report_without_timing(by_path)
    assert report_without_timing(by_name)["scenario"] == "corridor"


def test_an_existing_path_wins_over_a_builtin_name(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    mine = yaml.safe_load((PACKAGE_SCENARIOS / "corridor.yaml").read_text())
    mine["name"] = "mine"
    mine["max_steps"] = 5
    (tmp_path / "corridor").write_text(yaml.safe_dump(mine))
    code, out, _ = cli("run", "corridor", "--headless", "--report", "r.json")
    assert code == 0
    assert json.loads((tmp_path / "r.json").read_text())["scenario"] == "mine"


def test_subfolder_names_and_the_yaml_suffix(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("validate", "paper/square9", "leader_failure/physical.yaml",
                         "square9")
    assert (code, err) == (0, "")
    assert out.splitlines() == ["paper/square9: ok", "leader_failure/physical.yaml: ok",
                                "square9: ok"]


def test_neither_file_nor_name_is_exit_2_listing_the_builtins(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for command in (["run", "sqare9", "--headless"], ["validate", "sqare9"],
                    ["sweep", "sqare9", "--param", "seed=1"]):
        code, out, err = cli(*command)
        assert code == 2, command
        line = err.strip()
        assert "\n" not in line and "Traceback" not in line
        assert line.startswith("error: sqare9: file not found, and not a built-in scenario")
        for name in EXPECTED:
            assert name in line


def test_sweep_of_a_builtin_name_and_a_sweep_file_naming_one(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    small = ["--set", "max_steps=5", "--jobs", "1", "--no-progress"]
    assert cli("sweep", "square9", "--param", "behaviors.move_to_goal.weight=0.2,0.4",
               "--out", "a.csv", *small)[0] == 0
    (tmp_path / "grid.yaml").write_text(
        "sweep:\n  scenario: square9\n  params: {behaviors.move_to_goal.weight: [0.2, 0.4]}\n")
    assert cli("sweep", "grid.yaml", "--out", "b.csv", *small)[0] == 0
    a, b = (pd.read_csv(tmp_path / f).drop(columns=["wall_time_s"])
            for f in ("a.csv", "b.csv"))
    assert len(a) == 2 and a["steps"].tolist() == [5, 5]
    pd.testing.assert_frame_equal(a, b)


def test_scenarios_lists_each_builtin_with_its_description(cli):
    code, out, err = cli("scenarios")
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert len(lines) == len(EXPECTED)
    for line, name in zip(lines, EXPECTED):
        data = yaml.safe_load((PACKAGE_SCENARIOS / f"{name}.yaml").read_text())
        assert data["description"], name
        assert line.split() == [name, *data["description"].split()]
    code, out, _ = cli("scenarios", "--path")
    paths = out.splitlines()[1::2]
    assert [Path(p.strip()).resolve() for p in paths] == [
        (PACKAGE_SCENARIOS / f"{n}.yaml").resolve() for n in EXPECTED]


@pytest.mark.slow
def test_a_copy_of_the_package_alone_finds_its_scenarios(tmp_path):
    """What a wheel installs: the package folder, without the checkout around it."""
    site = tmp_path / "site"
    shutil.copytree(ROOT / "swarmphys", site / "swarmphys",
                    ignore=shutil.ignore_patterns("__pycache__"))
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site), "NUMBA_DISABLE_JIT": "1"}
    code = ("from swarmphys.spec import catalog;"
            "from swarmphys.tools import bench, soak;"
            "from swarmphys.spec.loading import load_scenario;"
            "from swarmphys.experiments.reproduce import pipeline;"
            f"assert catalog.folder().is_relative_to({str(site)!r});"
            "print(load_scenario(pipeline.PAPER_SCENARIO).name, bench.scenario('crowd1000').name,"
            " load_scenario(soak.DEFAULT_SCENARIO).name)")
    done = subprocess.run([sys.executable, "-c", code], cwd=work, env=env, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["paper-square9", "crowd1000", "square9"]
