"""End to end: the shipped scenarios validate and square9 runs headless."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_run_square9_headless(tmp_path):
    out = tmp_path / "report.json"
    proc = subprocess.run(
        [sys.executable, "-m", "swarmphys", "run", str(ROOT / "scenarios/square9.yaml"),
         "--headless", "--report", str(out)],
        capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "robot-robot collisions" in proc.stdout
    report = json.loads(out.read_text())
    assert report["scenario"] == "square9"
    assert report["robots"]["count"] == 9
    assert report["end_reason"] in {"all_done", "all_arrived", "max_steps", "stall"}


@pytest.mark.slow
def test_validate_shipped_scenarios():
    files = sorted(str(p) for p in (ROOT / "scenarios").rglob("*.yaml"))
    proc = subprocess.run([sys.executable, "-m", "swarmphys", "validate", *files],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(": ok") == len(files)


@pytest.mark.slow
def test_square9_is_the_calibrated_rigid_paper_at_its_table_1_cell():
    """square9 = paper/calibrated_rigid at (w1, w2) = (1, 0.3) (its comments say so),
    where the paper's Table 1 has 4 robots arriving; keep_distance at weight 0 adds
    nothing."""
    pytest.importorskip("matplotlib")   # experiments.reproduce draws figures: the reproduce extra
    from swarmphys import Simulation, load_scenario
    from swarmphys.experiments.reproduce.paper import paper_cell
    from swarmphys.output.report import build_report

    sims = [Simulation(load_scenario(s, o), record_trajectory=True).run() for s, o in (
        ("square9", []), ("paper/calibrated_rigid", ["behaviors.avoid_collision.weight=1.0",
                                                     "behaviors.move_to_goal.weight=0.3"]))]
    a, b = (sim.trajectory.arrays() for sim in sims)
    assert all(a[k].tobytes() == b[k].tobytes() for k in ("positions", "status"))
    ra, rb = (build_report(sim) for sim in sims)
    for k in ("steps", "end_reason", "robots", "arrival_steps", "collisions", "crashes"):
        assert ra[k] == rb[k], k
    assert ra["robots"]["arrived"] == paper_cell(1.0, 0.3).arrived == 4
