"""The trajectory's memory bound: a recording too large for memory is kept on disk
as it comes (``TrajectoryRecorder.spill``) and written as the same file."""

from __future__ import annotations

import zipfile

import pytest
from scenario_helpers import explicit, scenario

from swarmphys import Simulation, load_scenario
from swarmphys.core.records import trajectory
from swarmphys.core.records.trajectory import Trajectory, estimate_bytes, write_trajectory

MOVING = dict(
    robots=explicit((0.5, 0.5), (0.5, 1.5), (1.0, 1.0),
                    drive={"type": "unicycle", "max_angular_speed": 1.0, "heading_gain": 2.0},
                    lidar={"rays": 7, "range": 0.5}),
    obstacles=[{"type": "circle", "center": [2.0, 1.0], "radius": 0.2,
                "motion": {"waypoints": [[2.0, 0.5]], "speed": 0.3, "mode": "bounce"}}],
    behaviors={"move_to_goal": {"weight": 1.0}, "avoid_collision": {"weight": 1.0}},
    max_steps=60)


def members(path) -> list[tuple]:
    with zipfile.ZipFile(path) as z:
        return [(i.filename, i.CRC, i.compress_size, z.read(i)) for i in z.infolist()]


def test_the_estimate_by_hand():
    sc = scenario(**MOVING)
    # 61 snapshots × (3 robots × (16 + 1 + 4 · 7 + 8) + leader 16 + one mover 24)
    assert estimate_bytes(sc) == 61 * (3 * 53 + 16 + 24)
    sq = load_scenario("square9")
    assert estimate_bytes(sq) == (sq.max_steps + 1) * (9 * (16 + 1 + 4 * 12 + 8) + 16)


@pytest.mark.parametrize("sections", [MOVING, {}], ids=["headings-and-obstacles", "plain"])
def test_a_spilled_recording_keeps_no_rows_in_memory_and_writes_the_same_file(
        tmp_path, sections):
    sc = scenario(**{"max_steps": 40, **sections})
    kept = Simulation(sc, record_trajectory=True)
    kept.run()
    spilled = Simulation(sc, record_trajectory=True)
    spilled.trajectory.spill(tmp_path)
    most = 0
    while not spilled.done:
        spilled.step()
        most = max(most, len(spilled.trajectory.positions))
    assert most == 0 and spilled.trajectory.rows == kept.steps + 1
    got, want = spilled.trajectory.arrays(), kept.trajectory.arrays()
    assert sorted(got) == sorted(want)
    assert ({"headings", "obstacles"} <= set(want)) == bool(sections)
    for k in want:
        assert got[k].tobytes() == want[k].tobytes(), k
    write_trajectory(kept, tmp_path / "kept.npz")
    write_trajectory(spilled, tmp_path / "spilled.npz")
    assert members(tmp_path / "spilled.npz") == members(tmp_path / "kept.npz")
    assert Trajectory(tmp_path / "spilled.npz").steps == kept.steps
    spilled.trajectory.close()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.npz", "spilled.npz"]


def test_run_spills_a_trajectory_over_the_memory_bound(cli, tmp_path, monkeypatch):

    args = ["run", "square9", "--headless", "--quiet", "--set", "max_steps=30"]
    assert cli(*args, "--trajectory", tmp_path / "a.npz")[0] == 0
    spills = []
    real = trajectory.TrajectoryRecorder.spill
    monkeypatch.setattr(trajectory, "MAX_IN_MEMORY", 0)
    monkeypatch.setattr(trajectory.TrajectoryRecorder, "spill",
                        lambda self, d: (spills.append(d), real(self, d)))
    assert cli(*args, "--trajectory", tmp_path / "b.npz")[0] == 0
    assert spills == [str(tmp_path)]
    assert members(tmp_path / "a.npz") == members(tmp_path / "b.npz")


def test_run_refuses_a_trajectory_the_disk_cannot_hold_before_running(cli, tmp_path,
                                                                      monkeypatch):
    import shutil
    from collections import namedtuple

    monkeypatch.setattr(trajectory, "MAX_IN_MEMORY", 0)
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**6, 10**6 - 1000, 1000))
    code, _, err = cli("run", "square9", "--headless", "--set", "max_steps=100",
                       "--report", tmp_path / "r.json", "--trajectory", tmp_path / "t.npz")
    need = 101 * (9 * (16 + 1 + 4 * 12 + 8) + 16)
    assert code == 2 and "Traceback" not in err
    assert f"need up to {need / 2**30:.3g} GiB, {1000 / 2**30:.3g} GiB free" in err
    assert not (tmp_path / "r.json").exists() and not (tmp_path / "t.npz").exists()


def test_a_failed_spill_still_writes_the_report(cli, tmp_path, monkeypatch):
    import errno

    monkeypatch.setattr(trajectory, "MAX_IN_MEMORY", 0)
    real = trajectory._Spill.extend

    def extend(self, rec):
        if self.rows >= 10:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(self, rec)

    monkeypatch.setattr(trajectory._Spill, "extend", extend)
    code, _, err = cli("run", "square9", "--headless", "--quiet", "--set", "max_steps=30",
                       "--report", tmp_path / "r.json", "--trajectory", tmp_path / "t.npz")
    assert code == 2 and "Traceback" not in err
    assert ("--trajectory " + str(tmp_path / "t.npz") + ": not written: writing its rows at "
            "step 10 failed: No space left on device") in err
    assert (tmp_path / "r.json").exists() and not (tmp_path / "t.npz").exists()
    import json
    assert json.loads((tmp_path / "r.json").read_text())["steps"] == 30
