"""Same scenario and seed → the same report (timing aside), events and trajectory, bit for
bit, across separate processes (with different hash seeds)."""

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swarmphys.core.records.events import CATEGORIES
from swarmphys.output.report import TIMING_FIELDS, deterministic_part

# random starts, lidar noise and dropout, an obstacle, walls, crashes and arrivals:
# every source of randomness and every kind of event
SCENARIO = """
name: determinism
seed: 11
dt: 0.1
max_steps: 120
arena: {size: [3.0, 2.0], walls: true}
robots:
  count: 6
  formation: {type: random, region: [[0.2, 0.3], [1.0, 1.7]], min_separation: 0.02}
  radius: 0.08
  lidar: {rays: 8, range: 0.3, noise: 0.005, dropout: 0.1}
obstacles:
  - {type: circle, center: [1.6, 1.0], radius: 0.25}
  - {type: wall, points: [[2.0, 0.0], [2.0, 0.7]], thickness: 0.04}
target: {center: [2.6, 1.0], radius: 0.25, on_arrival: remove}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.02}
  move_to_goal: {weight: 0.6, speed: 1.0}
collisions: {crash_speed: 0.9, debounce_steps: 3}
faults: [{step: 5, robot: 5, kind: fail}]
"""


def run(tmp: Path, tag: str, hashseed: str, *extra: str) -> dict:
    out = {"report": tmp / f"{tag}.json", "events": tmp / f"{tag}.csv",
           "trajectory": tmp / f"{tag}.npz"}
    env = {**os.environ, "PYTHONHASHSEED": hashseed}
    proc = subprocess.run(
        [sys.executable, "-m", "swarmphys", "run", str(tmp / "s.yaml"), "--headless",
         "--quiet", *extra, *(a for k, p in out.items() for a in (f"--{k}", str(p)))],
        capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 0, proc.stderr
    with np.load(out["trajectory"]) as z:
        traj = {k: z[k] for k in z.files}
    return {"report": json.loads(out["report"].read_text()),
            "events": out["events"].read_bytes(), "trajectory": traj}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("det")
    (tmp / "s.yaml").write_text(SCENARIO)
    return run(tmp, "a", "1"), run(tmp, "b", "2"), run(tmp, "c", "1", "--seed", "12")


@pytest.mark.slow
def test_report_identical_except_timing(runs):
    a, b, _ = runs
    assert set(TIMING_FIELDS) <= set(a["report"])
    assert deterministic_part(a["report"]) == deterministic_part(b["report"])
    # the run is eventful enough for the comparison to mean something
    r = a["report"]
    assert r["collisions_total"]["events"] > 0 and r["steps"] > 10
    assert r["robots"]["crashed"] > 0 and r["robots"]["arrived"] > 0
    assert [(f["step"], f["robot"], f["kind"]) for f in r["faults"]] == [(5, 5, "fail")]


@pytest.mark.slow
def test_events_csv_identical_bytes(runs):
    a, b, _ = runs
    assert a["events"] == b["events"]
    rows = list(csv.DictReader(io.StringIO(a["events"].decode())))
    collisions = [row for row in rows if row["category"] in CATEGORIES]
    assert len(collisions) == a["report"]["collisions_total"]["events"]


@pytest.mark.slow
def test_trajectory_identical_bit_for_bit(runs):
    a, b, _ = runs
    ta, tb = a["trajectory"], b["trajectory"]
    assert set(ta) == set(tb) == {"positions", "status", "dt", "radius", "scenario",
                                  "leader", "readings", "collisions", "end_reason"}
    for k in ta:
        assert ta[k].dtype == tb[k].dtype and ta[k].shape == tb[k].shape
        assert ta[k].tobytes() == tb[k].tobytes(), k
    assert ta["positions"].shape == (a["report"]["steps"] + 1, 6, 2)


@pytest.mark.slow
def test_another_seed_gives_another_run(runs):
    a, _, c = runs
    assert c["report"]["seed"] == 12
    assert a["trajectory"]["positions"][0].tobytes() != c["trajectory"]["positions"][0].tobytes()
    assert a["report"]["scenario_hash"] != c["report"]["scenario_hash"]
