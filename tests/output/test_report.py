"""The report (SPEC §4), its flat row, and files written atomically."""

import json

import pytest
from scenario_helpers import explicit, simulation

from swarmphys.core.records.events import CATEGORIES
from swarmphys.output.report import (
    TIMING_FIELDS,
    atomic_write,
    build_report,
    deterministic_part,
    flat_metrics,
    write_report,
)


@pytest.fixture(scope="module")
def report():
    # robot 0 arrives (removed) at step 5 after 0.4 m; robot 1 is held by a wall
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.6)),
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
                     leader={"type": "robot", "id": 0},
                     obstacles=[{"type": "wall", "points": [[1.3, 1.4], [1.3, 1.9]]}],
                     target={"center": [1.5, 1.0], "radius": 0.1}, max_steps=12)
    sim.run()
    return build_report(sim)


def test_report_by_hand(report):
    assert report["steps"] == 12 and report["end_reason"] == "max_steps"
    assert report["robots"] == {"count": 2, "arrived": 1, "crashed": 0, "failed": 0,
                                "active": 1}
    assert report["arrival_steps"] == [5, None]
    assert report["first_arrival_step"] == report["last_arrival_step"] == 5
    assert report["collisions"]["robot_wall"] == {"events": 1, "episodes": 1}
    assert report["collisions_total"] == {"events": 1, "episodes": 1}
    assert report["weights"] == {"move_to_goal": 1.0}
    # robots 0.6 m apart, moving in parallel: the closest they came is 0.6 − 0.2
    assert report["min_robot_separation"] == pytest.approx(0.4, abs=1e-6)
    assert 0 < report["mean_speed"] <= 1.0
    json.dumps(report, allow_nan=False)


def test_flat_metrics_row(report):
    row = flat_metrics(report)
    assert row["arrived"] == 1 and row["count"] == 2 and row["last_arrival_step"] == 5
    for c in CATEGORIES:
        assert row[f"{c}_events"] == report["collisions"][c]["events"]
    assert row["collision_events"] == 1 and row["crash_count"] == 0
    assert all(not isinstance(v, (dict, list)) for v in row.values())


def test_deterministic_part_drops_only_timing(report):
    d = deterministic_part(report)
    assert set(report) - set(d) == set(TIMING_FIELDS)


def test_failed_write_keeps_the_earlier_file(tmp_path):
    path = tmp_path / "r.json"
    path.write_text("old\n")

    def boom(tmp):
        with open(tmp, "w") as fh:
            fh.write("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        atomic_write(path, boom)
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]     # no temporary left
    with pytest.raises(ValueError):
        write_report({"x": float("nan")}, path)                    # JSON has no NaN
    assert path.read_text() == "old\n"


def test_written_files_follow_the_umask(tmp_path):
    import os

    old = os.umask(0o022)
    try:
        write_report({"a": 1}, tmp_path / "r.json")
    finally:
        os.umask(old)
    assert (tmp_path / "r.json").stat().st_mode & 0o777 == 0o644


def test_metric_columns_are_the_keys_of_a_flat_row_in_order():
    from pathlib import Path

    from swarmphys import Simulation, load_scenario
    from swarmphys.output.report import METRIC_COLUMNS, build_report, flat_metrics

    sq = Path(__file__).resolve().parents[2] / "scenarios" / "square9.yaml"
    row = flat_metrics(build_report(Simulation(load_scenario(sq, ["max_steps=3"])).run()))
    assert list(row) == METRIC_COLUMNS and len(set(METRIC_COLUMNS)) == len(METRIC_COLUMNS)
