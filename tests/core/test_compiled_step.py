"""The compiled step (swarmphys.core.paths.compiled_step): ``Simulation.step()`` of a run inside
the compiled run's model that something watches step by step gives the report, the
events and the trajectory of the general kinematic step, bit for bit."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from swarmphys import Simulation, load_scenario
from swarmphys.core.paths import whole_run
from swarmphys.errors import UsageError
from swarmphys.output.report import build_report
from swarmphys.spec.loading import scenario_from_data

ROOT = Path(__file__).resolve().parent.parent.parent


def _module(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


golden = _module("golden", ROOT / "scripts" / "golden.py")
random_runs = _module("whole_run_tests", ROOT / "tests" / "core" / "test_whole_run.py")


class Watch:
    """An observer of every step's end: the whole-run call cannot stand in for it."""

    phases = ("end",)

    def __init__(self) -> None:
        self.seen = 0

    def on_phase(self, sim, phase) -> None:
        self.seen += 1


def stepped(sc, step: str) -> dict:
    rows: list[dict] = []
    sim = Simulation(sc, record_trajectory=True, event_sink=rows.extend, step=step)
    watch = Watch()
    sim.attach(watch)
    while sim.step():
        pass
    report = build_report(sim)
    assert watch.seen == sim.steps
    path = report.pop("step_path")
    for k in ("wall_time_s", "steps_per_second"):
        report.pop(k)
    return {"path": path, "report": json.dumps(report, sort_keys=True), "events": rows,
            **sim.trajectory.arrays(), "world": sim.world.positions(), "scan": sim.readings,
            "command": sim.command}


def same(sc) -> dict:
    """Step ``sc`` on the compiled step and on the general one; assert every output equal."""
    before = whole_run.fallbacks[0]
    fast, general = stepped(sc, "auto"), stepped(sc, "general")
    assert (fast["path"], general["path"]) == ("compiled", "general")
    assert whole_run.fallbacks[0] == before
    assert fast["report"] == general["report"]
    assert fast["events"] == general["events"]
    for key in ("positions", "status", "leader", "readings", "world", "scan", "command"):
        a, b = fast[key], general[key]
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), key   # NaN rows of removed robots included
    return fast


COMPILED = ["kinematic_square9", "kinematic_corridor", "kinematic_paper_square9",
            *(c for c in golden.KINEMATIC_CASES if c.startswith("calibrated"))]


@pytest.mark.parametrize("case", [c if c == "kinematic_square9" else
                                  pytest.param(c, marks=pytest.mark.slow) for c in COMPILED])
def test_the_kinematic_goldens_stepped(case):
    path, sets = golden.KINEMATIC_CASES[case]
    out = same(load_scenario(ROOT / path, sets))
    assert json.loads(out["report"])["steps"] > 50


def test_robot_robot_events_and_crashes_come_out_in_pymunks_order():
    """Six robots in a row driven into each other and a wall: robot–robot begins that
    share a substep, crashes, parked robots; the events' order and points are pymunk's."""
    data = random_runs.base(max_steps=120, collisions={"crash_speed": 0.05,
                                                         "debounce_steps": 2})
    data["robots"]["count"] = 6
    data["robots"]["formation"] = {"type": "explicit", "positions": [
        [0.5, 1.5], [0.72, 1.5], [0.94, 1.5], [1.16, 1.52], [1.6, 1.4], [1.6, 1.62]]}
    data["target"] = {"center": [3.5, 1.5], "radius": 0.3, "on_arrival": "stop"}
    data["obstacles"] = [{"type": "wall", "points": [[2.5, 0.5], [2.5, 2.5]],
                          "thickness": 0.05}]
    report = json.loads(same(scenario_from_data(data))["report"])
    assert report["collisions"]["robot_robot"]["events"] >= 3
    assert report["crashes"]


@pytest.mark.slow
@pytest.mark.parametrize("on_crash", ["stop", "continue"])
def test_leader_over_stepped(on_crash):
    """``leader.over: unarrived`` and ``all`` with arrivals that remove the robots and
    crashes: the compiled step gives the general step's leader, bit for bit. The three
    readings' leaders differ; with crashes that do not park the robots, ``unarrived``
    is ``active``."""
    leaders = {}
    for over in ("active", "unarrived", "all"):
        sc = load_scenario("paper/calibrated_kinematic", [
            f"leader.over={over}", "target.on_arrival=remove", f"collisions.on_crash={on_crash}",
            "behaviors.avoid_collision.weight=9.5", "behaviors.move_to_goal.weight=2.0",
            "max_steps=900"])
        out = same(sc)
        report = json.loads(out["report"])
        assert report["robots"]["arrived"] > 0 and report["crashes"]
        leaders[over] = out["leader"]
    assert (leaders["active"].tobytes() == leaders["unarrived"].tobytes()) == \
        (on_crash == "continue")
    assert leaders["unarrived"].tobytes() != leaders["all"].tobytes()


@pytest.mark.slow  # about a minute: each example is stepped on both paths
@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(random_runs.scenarios())
def test_random_in_model_scenarios_stepped(data):
    same(random_runs.in_model(data))


def test_step_compiled_steps_and_an_observer_inside_the_step_takes_the_general_one():
    sc = load_scenario("paper/square9_kinematic", ["max_steps=30"])
    sim = Simulation(sc, step="compiled")
    assert sim.step() and sim.step_path == "compiled" and sim.steps == 1
    assert sim.sensed is None and sim.last_scan.command.shape == (9, 2)

    class Physics:
        phases = ("physics",)

        def on_phase(self, sim, phase):
            pass

    sim = Simulation(sc)
    sim.attach(Physics())
    sim.run()
    assert sim.step_path == "general" and sim.steps == 30
    sim = Simulation(sc, step="compiled")
    sim.attach(Physics())
    with pytest.raises(UsageError, match="Physics watches physics"):
        sim.step()


def test_begin_step_senses_what_the_general_step_senses():
    sc = load_scenario("paper/square9_kinematic", ["max_steps=40"])
    fast, general = Simulation(sc), Simulation(sc, step="general")
    fast.attach(Watch())
    for _ in range(25):
        assert fast.begin_step() and general.begin_step()
        a, b = fast.sensed, general.sensed
        for field in ("positions", "velocities", "readings", "leader", "has_leader",
                      "ref_distance"):
            assert np.asarray(getattr(a, field)).tobytes() == \
                np.asarray(getattr(b, field)).tobytes(), field
        assert np.array_equal(fast.sensed_robots, general.sensed_robots)
        fast.step()
        general.step()
    assert fast.step_path == "compiled"


def handed_over(fast, general) -> tuple[dict, dict]:
    """Run both to the end; ``fast`` must have left the compiled step: both reports
    without their timing and path."""
    fast.run()
    general.run()
    assert fast.step_path == "general"
    a, b = build_report(fast), build_report(general)
    for r in (a, b):
        for k in ("wall_time_s", "steps_per_second", "step_path"):
            r.pop(k)
    return a, b


def test_a_world_changed_from_outside_hands_the_run_to_the_general_step():
    """A robot teleported between steps: the compiled state no longer is the world's,
    so the general step takes over from there, with the general path's numbers."""
    sc = load_scenario("paper/square9_kinematic", ["max_steps=200"])
    fast, general = Simulation(sc), Simulation(sc, step="general")
    fast.attach(Watch())
    for sim in (fast, general):
        for _ in range(20):
            sim.step()
        sim.world.teleport(4, (2.4, 3.1))
    assert fast.step_path == "compiled"
    a, b = handed_over(fast, general)
    assert a == b and a["steps"] > 20


def test_a_hand_over_after_arrivals_keeps_where_they_arrived():
    """``leader.over: all`` with arrivals that remove the robots: after a hand-over the
    general step's leader still counts the removed robots where they arrived."""
    sc = load_scenario("paper/calibrated_kinematic", [
        "leader.over=all", "target.on_arrival=remove", "behaviors.avoid_collision.weight=9.5",
        "behaviors.move_to_goal.weight=2.0", "max_steps=900"])
    fast, general = Simulation(sc, record_trajectory=True), \
        Simulation(sc, step="general", record_trajectory=True)
    fast.attach(Watch())
    while not (fast.arrival_step >= 0).any():
        assert fast.step()
    for _ in range(fast.steps):
        general.step()
    assert fast.step_path == "compiled" and not fast.world.in_world.all()
    i = int(np.flatnonzero(fast.status == 0)[0])
    for sim in (fast, general):
        sim.world.teleport(i, sim.world.positions()[i] + (0.001, 0.0))
    a, b = handed_over(fast, general)
    assert a == b and a["robots"]["arrived"] > 1
    assert fast.trajectory.arrays()["leader"].tobytes() == \
        general.trajectory.arrays()["leader"].tobytes()


@pytest.mark.parametrize("case", ["face", "edge_line", "diamond", "polygon"])
def test_boxes_and_polygons_stepped(case):
    """A robot driven into a box's face, along its edge's line, into a box corner first
    and into a polygon, at three substeps a step, crashing: stepped on the compiled step,
    the general step's numbers and pymunk's events."""
    data = random_runs.box_world(random_runs.BOX_WORLDS[case], 1.5, 0.2, "continue")
    out = same(scenario_from_data(data))
    assert random_runs.obstacle_events(out)
