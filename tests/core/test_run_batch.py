"""``swarmphys.run_batch`` gives the reports of the same runs one by one, in their order,
for any chunking and any number of numba threads."""

import numba
import pytest

from swarmphys import Simulation, load_scenario, run_batch
from swarmphys.output.report import TIMING_FIELDS, build_report

OVERRIDES = [[f"behaviors.avoid_collision.weight={w1}", f"behaviors.move_to_goal.weight={w2}",
              "max_steps=900"] for w1, w2 in ((0.6, 0.1), (1.0, 0.3), (9.5, 2.0), (4.0, 6.0))]
SEEDS = [1, 2, 3]


def pinned(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in TIMING_FIELDS}


@pytest.fixture(scope="module")
def one_by_one():
    return [pinned(build_report(Simulation(load_scenario("paper/calibrated_kinematic", ov,
                                                         seed)).run()))
            for ov in OVERRIDES for seed in SEEDS]


@pytest.mark.slow
@pytest.mark.parametrize(("chunk", "threads"), [(64, 2), (5, 1), (1, 2), (7, 2)])
def test_any_chunking_and_threads_give_the_runs_one_by_one(one_by_one, chunk, threads):
    was = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        got = run_batch("paper/calibrated_kinematic", OVERRIDES, SEEDS, chunk=chunk)
    finally:
        numba.set_num_threads(was)
    assert [pinned(r) for r in got] == one_by_one
    assert {r["step_path"] for r in got} == {"compiled"}
    assert sum(r["collisions_total"]["events"] for r in got) > 10


@pytest.mark.slow
def test_runs_outside_the_model_run_one_by_one_in_their_place():
    scenarios = [load_scenario("square9", ["max_steps=120"]),
                 load_scenario("paper/square9_kinematic", ["max_steps=300"]),
                 load_scenario("square9", ["max_steps=120", "physics.contacts=kinematic"])]
    got = run_batch(scenarios)
    want = [build_report(Simulation(sc).run()) for sc in scenarios]
    assert [pinned(r) for r in got] == [pinned(r) for r in want]
    assert [r["step_path"] for r in got] == ["small", "compiled", "compiled"]
    with pytest.raises(ValueError, match="one scenario"):
        run_batch(scenarios, overrides=[[]])


@pytest.mark.slow
def test_leader_over_in_a_batch_gives_the_general_steps_reports():
    """Every ``leader.over`` reading, with arrivals that remove the robots and crashes
    that park them, and ``unarrived`` with arrivals that keep the robots active, in one
    compiled batch: the general step's reports; the three readings' differ."""
    sets = ["behaviors.avoid_collision.weight=9.5", "behaviors.move_to_goal.weight=2.0",
            "max_steps=900"]
    overrides = [[f"leader.over={over}", "target.on_arrival=remove", *sets]
                 for over in ("active", "unarrived", "all")]
    overrides.append(["leader.over=unarrived", "target.on_arrival=continue", *sets])
    got = run_batch("paper/calibrated_kinematic", overrides)
    want = [build_report(Simulation(load_scenario("paper/calibrated_kinematic", ov),
                                    step="general").run()) for ov in overrides]
    assert [r["step_path"] for r in got] == ["compiled"] * 4
    assert [pinned(r) for r in got] == [{**pinned(r), "step_path": "compiled"} for r in want]
    assert len({str(pinned(r)) for r in got[:3]}) == 3


@pytest.mark.slow
def test_box_and_polygon_worlds_in_a_batch_give_the_general_steps_reports():
    """Robots driven into boxes and polygons (test_whole_run's box worlds), with crashes
    that stop them and not, in compiled batches of any chunking: the general step's
    reports."""
    import importlib.util
    from pathlib import Path

    from swarmphys.spec.loading import scenario_from_data

    spec = importlib.util.spec_from_file_location(
        "whole_run_tests", Path(__file__).with_name("test_whole_run.py"))
    runs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(runs)
    BOX_WORLDS, box_world = runs.BOX_WORLDS, runs.box_world
    scenarios = [scenario_from_data(box_world(ob, speed, crash, on_crash))
                 for ob in BOX_WORLDS.values() for speed, crash, on_crash in
                 ((0.5, None, "stop"), (1.5, 0.2, "stop"), (1.5, 0.2, "continue"))]
    want = [pinned(build_report(Simulation(sc, step="general").run())) for sc in scenarios]
    for chunk in (64, 5):
        got = run_batch(scenarios, chunk=chunk)
        assert [r["step_path"] for r in got] == ["compiled"] * len(scenarios)
        assert [pinned(r) for r in got] == [{**r, "step_path": "compiled"} for r in want]
    assert sum(r["collisions"]["robot_obstacle"]["events"] for r in want) > 20
    assert sum(len(r["crashes"]) for r in want) > 5
