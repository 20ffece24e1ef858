"""End to end: the shipped scenarios validate and square9 runs headless."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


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


def test_validate_shipped_scenarios():
    files = sorted(str(p) for p in (ROOT / "scenarios").rglob("*.yaml"))
    proc = subprocess.run([sys.executable, "-m", "swarmphys", "validate", *files],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count(": ok") == len(files)
