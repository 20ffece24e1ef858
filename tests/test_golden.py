"""Results pinned bit for bit: reports, events and trajectories of the shipped scenarios
and of a noisy, communication-limited run with faults, against the files
``scripts/golden.py`` wrote before the code was reorganised (docs/reference/testing.md).
The cases the small-swarm step takes (swarmphys.core.paths.small) are pinned through it and
through the general step."""

import importlib.util
import json
from pathlib import Path

import pytest

from swarmphys import Simulation, load_scenario

ROOT = Path(__file__).resolve().parent.parent
_spec = importlib.util.spec_from_file_location("golden", ROOT / "scripts" / "golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)


def _pinned(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in golden.UNPINNED}


SMALL = {"square9", "corridor", "paper_square9"}
"""The cases the small-swarm step takes; the others have faults, noise, a robot leader
or 100 robots."""

SLOW = {"crowd100"}
"""Cases run only in the full suite: 100 robots take ~15× the time of the others."""

CASES = [pytest.param(c, p, marks=pytest.mark.slow) if c in SLOW else (c, p) for c, p in
         [(c, "auto") for c in sorted(golden.CASES)] + [(c, "general") for c in sorted(SMALL)]]


def test_the_small_step_takes_the_cases_it_models():
    took = {c for c in golden.CASES
            if Simulation(load_scenario(ROOT / golden.CASES[c])).small is not None}
    assert took == SMALL


@pytest.mark.parametrize(("case", "path"), CASES)
def test_results_are_the_pinned_ones(case, path, tmp_path, monkeypatch):
    out = golden.run_case(case, tmp_path, ["--step", path])
    want = golden.GOLDEN / case
    got_report = json.loads(out["report"].read_text())
    want_report = json.loads((want / "report.json").read_text())
    assert _pinned(got_report) == _pinned(want_report)
    assert out["events"].read_bytes() == (want / "events.csv").read_bytes()
    got, pinned = (json.loads(f.read_text()) for f in (out["trajectory"],
                                                       want / "trajectory.json"))
    for k in golden.UNPINNED_ARRAYS:
        got.pop(k), pinned.pop(k)
    assert got == pinned


def _same_as_pinned(case: str, out: dict) -> None:
    want = golden.GOLDEN / case
    got_report = json.loads(out["report"].read_text())
    want_report = json.loads((want / "report.json").read_text())
    assert _pinned(got_report) == _pinned(want_report)
    assert out["events"].read_bytes() == (want / "events.csv").read_bytes()
    got, pinned = (json.loads(f.read_text()) for f in (out["trajectory"],
                                                       want / "trajectory.json"))
    for k in golden.UNPINNED_ARRAYS:
        got.pop(k), pinned.pop(k)
    assert got == pinned


COMPILED = {"kinematic_square9", "kinematic_corridor", "kinematic_paper_square9",
            *(c for c in golden.KINEMATIC_CASES if c.startswith("calibrated"))}
"""The kinematic cases the compiled run models (swarmphys.core.paths.whole_run); the others
have faults, noise, a robot leader or 100 robots."""


@pytest.mark.parametrize(("case", "path"), [
    pytest.param(c, "auto", marks=pytest.mark.slow) if "crowd100" in c else (c, "auto")
    for c in sorted(golden.KINEMATIC_CASES)] + [(c, "general") for c in sorted(COMPILED)])
def test_kinematic_results_are_the_pinned_ones(case, path, tmp_path):
    """The kinematic contact model, pinned from the general kinematic path before the
    compiled run existed (issue 22): every case with ``physics.contacts=kinematic``, and
    ``paper/calibrated_kinematic`` at two cells of Table 1 and two of Table 2; ``auto``
    takes the compiled run where it models the case, ``general`` the general step."""
    out = golden.run_case(case, tmp_path, ["--step", path])
    _same_as_pinned(case, out)
    assert (json.loads(out["report"].read_text())["step_path"] == "compiled") == \
        (case in COMPILED and path == "auto")


def test_the_compiled_run_takes_the_cases_it_models():
    from swarmphys.core.paths import whole_run

    took = set()
    for c, (path, sets) in golden.KINEMATIC_CASES.items():
        if whole_run.refusal(Simulation(load_scenario(ROOT / path, sets))) is None:
            took.add(c)
    assert took == COMPILED


def test_the_kinematic_pinned_runs_are_not_trivial():
    """They arrive, crash and collide, in every category the paper grid has."""
    reports = {c: json.loads((golden.GOLDEN / c / "report.json").read_text())
               for c in golden.KINEMATIC_CASES}
    assert all(r["steps"] > 100 for r in reports.values())
    calibrated = [r for c, r in reports.items() if c.startswith("calibrated")]
    assert all(r["robots"]["arrived"] >= 1 and r["crashes"] for r in calibrated)
    assert reports["kinematic_crowd100"]["collisions_total"]["events"] > 100
    assert reports["kinematic_noisy"]["faults"]


def test_the_pinned_runs_are_not_trivial():
    """Each case ran, and together they exercise arrivals, faults, crashes, collisions."""
    reports = {c: json.loads((golden.GOLDEN / c / "report.json").read_text())
               for c in golden.CASES}
    assert all(r["steps"] > 50 for r in reports.values())
    noisy = reports["noisy"]
    assert {f["kind"] for f in noisy["faults"]} >= {"lidar_degrade", "motor_weak", "lidar_off",
                                                      "vanish", "leader_loss"}
    assert noisy["crashes"] and noisy["leader_spread"]["max"] > 0
    assert reports["crowd100"]["collisions_total"]["events"] > 100
    assert reports["leader_failure_physical"]["end_reason"] != \
        reports["leader_failure_virtual"]["end_reason"] or \
        reports["leader_failure_physical"]["robots"] != reports["leader_failure_virtual"]["robots"]


def test_one_changed_bit_changes_a_digest(tmp_path):
    import numpy as np

    a = np.linspace(0.0, 1.0, 7)
    b = a.copy()
    b[3] = np.nextafter(b[3], 2.0)
    np.savez(tmp_path / "a.npz", positions=a)
    np.savez(tmp_path / "b.npz", positions=b)
    assert golden.array_digests(tmp_path / "a.npz") != golden.array_digests(tmp_path / "b.npz")
