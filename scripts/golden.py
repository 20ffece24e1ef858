"""Regenerate the pinned results of tests/test_golden.py: ``python scripts/golden.py``.

For each case, ``swarmphys run --headless`` writes the report, the events CSV
and the trajectory; the report and the events are kept whole
(``tests/golden/<case>/report.json``, ``events.csv``), the trajectory as the
SHA-256 of each of its arrays (``trajectory.json``), which keeps the repository
small. Only rerun this when a change is *meant* to change results, and say so
in the commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"

CASES = {
    "square9": "scenarios/square9.yaml",
    "corridor": "scenarios/corridor.yaml",
    "crowd100": "scenarios/crowd100.yaml",
    "paper_square9": "scenarios/paper/square9.yaml",
    "leader_failure_physical": "scenarios/leader_failure/physical.yaml",
    "leader_failure_virtual": "scenarios/leader_failure/virtual.yaml",
    "noisy": "tests/golden/noisy.yaml",
}
"""Case name → scenario file, relative to the repository root."""

KINEMATIC = "physics.contacts=kinematic"
KINEMATIC_CASES = {
    **{f"kinematic_{name}": (path, [KINEMATIC]) for name, path in CASES.items()},
    "calibrated_kinematic_t1_0.6_0.1": ("scenarios/paper/calibrated_kinematic.yaml",
                                        ["behaviors.avoid_collision.weight=0.6",
                                         "behaviors.move_to_goal.weight=0.1"]),
    "calibrated_kinematic_t1_1.0_0.3": ("scenarios/paper/calibrated_kinematic.yaml",
                                        ["behaviors.avoid_collision.weight=1.0",
                                         "behaviors.move_to_goal.weight=0.3"]),
    "calibrated_kinematic_t2_9.5_2.0": ("scenarios/paper/calibrated_kinematic.yaml",
                                        ["behaviors.avoid_collision.weight=9.5",
                                         "behaviors.move_to_goal.weight=2.0"]),
    "calibrated_kinematic_t2_8.6_2.5": ("scenarios/paper/calibrated_kinematic.yaml",
                                        ["behaviors.avoid_collision.weight=8.6",
                                         "behaviors.move_to_goal.weight=2.5"]),
}
"""Kinematic case name → (scenario file, ``--set`` overrides): every case of :data:`CASES`
with ``physics.contacts=kinematic``, and ``paper/calibrated_kinematic`` at two cells of
the paper's Table 1 and two of Table 2 (recorded from the kinematic path before the
compiled run existed, issue 22; the calibrated ones may be regenerated when the fit
changes that scenario)."""

ALL_CASES = {**{k: (v, []) for k, v in CASES.items()}, **KINEMATIC_CASES}
"""Every pinned case: name → (scenario file, overrides)."""

UNPINNED = ("wall_time_s", "steps_per_second", "scenario_hash", "swarmphys_version",
            "pymunk_version", "step_path")
"""Report fields not compared: timing, and what other keys or versions change without
changing a result (docs/reference/testing.md)."""

UNPINNED_ARRAYS = ("scenario",)
"""Trajectory arrays not compared: the resolved scenario as JSON, for the same reason
as ``scenario_hash``."""


def array_digests(npz: Path) -> dict[str, str]:
    """SHA-256 of each array of a trajectory file: dtype, shape and raw bytes."""
    out = {}
    with np.load(npz, allow_pickle=False) as z:
        for k in sorted(z.files):
            a = np.ascontiguousarray(z[k])
            h = hashlib.sha256(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
            out[k] = h.hexdigest()
    return out


def run_case(name: str, folder: Path, extra: list[str] = ()) -> dict[str, Path]:
    """Run case ``name`` into ``folder``; returns its report, events and trajectory digests
    (``extra``: more arguments of ``swarmphys run``, e.g. ``--step general``)."""
    from swarmphys.cli import main

    folder.mkdir(parents=True, exist_ok=True)
    report, events, traj = folder / "report.json", folder / "events.csv", folder / "t.npz"
    path, overrides = ALL_CASES[name]
    sets = [a for o in overrides for a in ("--set", o)]
    code = main(["run", "--headless", "--quiet", str(ROOT / path), *sets, *extra, "--report",
                 str(report), "--events", str(events), "--trajectory", str(traj)])
    if code != 0:
        raise RuntimeError(f"{name}: swarmphys run exited {code}")
    digests = folder / "trajectory.json"
    digests.write_text(json.dumps(array_digests(traj), indent=2, sort_keys=True) + "\n")
    traj.unlink()
    return {"report": report, "events": events, "trajectory": digests}


def main(names: list[str]) -> int:
    for name in names or ALL_CASES:
        run_case(name, GOLDEN / name)
        print(f"{name}: written to {GOLDEN / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
