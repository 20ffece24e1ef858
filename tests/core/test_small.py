"""The small-swarm step (swarmphys.core.small) gives the general step's numbers bit for bit.

Each run goes twice, through the small-swarm step and with it switched off
(``SMALL_UP_TO = 0``), and everything a run writes is compared exactly: the report
(less its timings), every event row, every step's positions, statuses, leader and
readings. Scenarios the module does not model go to the general step."""

import json

import numpy as np
import pytest
from scenario_helpers import scenario

from swarmphys import Simulation, load_scenario
from swarmphys.core import small
from swarmphys.core.controller import Controller
from swarmphys.core.end_rules import EndRules
from swarmphys.output.report import build_report
from swarmphys.spec import scenario as spec
from swarmphys.spec.behaviors import BehaviorParams, register_behavior, unregister_behavior
from swarmphys.spec.catalog import builtin_path


def record(name: str, overrides: list[str], small_path: bool, monkeypatch) -> dict:
    with monkeypatch.context() as m:
        if not small_path:
            m.setattr(small, "SMALL_UP_TO", 0)
        rows: list[dict] = []
        sim = Simulation(load_scenario(builtin_path(name), overrides), record_trajectory=True,
                         event_sink=rows.extend)
        assert (sim.small is not None) is small_path, small.refusal(sim)
        sim.run()
    report = build_report(sim)
    for timing in ("wall_time_s", "steps_per_second"):
        report.pop(timing)
    return {"report": json.dumps(report, sort_keys=True), "events": rows,
            **sim.trajectory.arrays(), "steps": sim.steps, "end": sim.end_reason}


@pytest.mark.parametrize(("name", "overrides"), [
    ("square9", []),                                         # arrivals (remove), stall
    ("paper/square9", ["max_steps=700"]),                    # jitter, crash speed, no walls
    ("corridor", ["max_steps=400"]),                         # walls
    ("square9", ["target.on_arrival=stop", "stall.steps=60",  # parked robots, a short stall
                 "behaviors.keep_distance.weight=0.5", "behaviors.keep_distance.distance=0.5"]),
    ("square9", ["target.on_arrival=continue", "behaviors.avoid_collision.mode=repulsive",
                 "behaviors.keep_distance.weight=0.3", "max_steps=400"]),   # own D_ref
    ("crowd100", ["robots.count=64", "max_steps=120"]),      # the largest small swarm
])
def test_the_small_step_gives_the_general_bits(name, overrides, monkeypatch):
    fast = record(name, overrides, True, monkeypatch)
    general = record(name, overrides, False, monkeypatch)
    assert fast["steps"] > 100
    assert fast["report"] == general["report"]
    assert fast["events"] == general["events"]
    for key in ("positions", "status", "leader", "readings"):
        a, b = fast[key], general[key]
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), key   # NaN rows of removed robots included


def test_the_cases_cover_every_end_and_arrival():
    """The runs above end for every reason the small step decides (a check of the
    cases, so that the comparison is not vacuous)."""
    ends = {}
    for name, ov in [("square9", []), ("corridor", ["max_steps=400"]),
                     ("square9", ["target.on_arrival=continue", "target.radius=5",   # at 3 cm/s
                                  "max_steps=400"])]:
        sim = Simulation(load_scenario(builtin_path(name), ov))
        assert sim.small is not None
        sim.run()
        ends[sim.end_reason] = sim
    assert set(ends) == {"stall", "max_steps", "all_arrived"}
    assert (ends["stall"].arrival_step >= 0).sum() > 0


def test_the_pairwise_sum_is_numpys():
    rng = np.random.default_rng(3)
    for n in range(129):
        for _ in range(5):
            a = rng.lognormal(0, 4, n)
            want = float(a.sum())
            assert small._pairwise_sum(a, n) == want
            assert small._pairwise_sum.py_func(a, n) == want


FIXED = {"type": "circle", "center": [2.5, 0.4], "radius": 0.1}


def simulation(*, lidar: str = "fast", controller=Controller, end_rules=EndRules.of,
               **sections) -> Simulation:
    return Simulation(scenario(**sections), lidar=lidar, controller=controller,
                      end_rules=end_rules)


def _custom_rules(sc, pos):
    return EndRules.of(sc, pos, stall=False)


class _MyController(Controller):
    pass


@pytest.mark.parametrize(("sections", "kwargs", "why"), [
    ({"arena": {"size": [8.0, 6.0]},
      "robots": {"count": 65, "formation": {"type": "grid", "center": [4, 3],
                                            "spacing": 0.3}}}, {}, "65 robots"),
    ({"physics": {"contacts": "kinematic"}}, {}, "contacts"),
    ({"physics": {"substep_rule": "closing"}}, {}, "substep rule closing"),
    ({}, {"lidar": "segment"}, "segment lidar"),
    ({"robots": {"lidar": {"noise": 0.01}}}, {}, "noise"),
    ({"robots": {"lidar": {"dropout": 0.1}}}, {}, "dropout"),
    ({"robots": {"lidar": {"frame": "robot"}}}, {}, "robots.lidar.frame"),
    ({"robots": {"lidar": {"angle_start": -1.0, "angle_end": 1.0}}}, {}, "robots.lidar.angle"),
    ({"faults": [{"kind": "fail", "robot": 0, "step": 5}]}, {}, "faults"),
    ({"communication": {"range": 1.0}}, {}, "communication"),
    ({"communication": {"loss": 0.1}}, {}, "communication"),
    ({"leader": {"type": "robot", "id": 0}}, {}, "RobotLeader"),
    ({}, {"controller": _MyController}, "controller"),
    ({"robots": [{"count": 1, "formation": {"type": "explicit", "positions": [[1.0, 1.0]]}},
                 {"count": 1, "formation": {"type": "explicit", "positions": [[2.0, 1.0]]}}]},
     {}, "groups"),
    ({"robots": {"waypoints": [[3.0, 1.0]]}}, {}, "robots.waypoints"),
    ({"robots": {"name": "a"}}, {}, "robots.name"),
    ({"leader": {"type": "virtual", "scope": "swarm"}}, {}, "leader.scope"),
    # a list's entries by index, in the dotted style of the errors
    ({"obstacles": [FIXED, {**FIXED, "center": [3.0, 1.6], "motion": {"angular_velocity": 1.0}}]},
     {}, "obstacles.1.motion (not modelled here)"),
    ({"obstacles": [{**FIXED, "pushable": {"mass": 1.0}}]}, {}, "obstacles.0.pushable"),
    ({"obstacles": [FIXED, {"random": {"count": 1, "size": 0.1, "region": [[2.0, 0.0],
                                                                           [3.0, 0.5]]}}]},
     {}, "obstacles.1: a RandomObstacles"),
])
def test_what_it_does_not_model_goes_to_the_general_step(sections, kwargs, why):
    sim = simulation(**sections, **kwargs)
    reason = small.refusal(sim)
    assert sim.small is None and reason is not None and why in reason


def test_the_scenarios_own_end_rules_only():
    assert simulation().small is not None
    assert simulation(end_rules=_custom_rules).small is not None   # the rules, less stall

    class Rules(EndRules):
        pass

    sim = simulation(end_rules=lambda sc, pos: Rules(EndRules.of(sc, pos).rules))
    assert sim.small is None and "end rules" in small.refusal(sim)


def test_a_behavior_registered_from_python_goes_to_the_general_step():
    class SpinParams(BehaviorParams):
        speed: float = 0.1

    @register_behavior("spin_small_test", SpinParams)
    def spin(obs, p):
        return np.zeros((len(obs.positions), 2))

    try:
        sim = simulation(behaviors={"spin_small_test": {"weight": 1.0}})
        assert sim.small is None and "spin_small_test" in small.refusal(sim)
    finally:
        unregister_behavior("spin_small_test")


def test_a_key_it_does_not_know_goes_to_the_general_step(monkeypatch):
    """A feature added to the format later (here: pretend ``arena.walls`` is one) sends
    runs that use it to the general step, and leaves the others on the small one."""
    monkeypatch.setitem(small._KNOWN, spec.Arena, {"size"})
    default = spec.Arena.model_fields["walls"].default
    assert simulation(arena={"size": [8.0, 6.0], "walls": default}).small is not None
    sim = simulation(arena={"size": [8.0, 6.0], "walls": not default})
    assert sim.small is None and "arena.walls" in small.refusal(sim)
    monkeypatch.delitem(small._KNOWN, spec.CircleObstacle)
    sim = simulation(arena={"size": [8.0, 6.0], "walls": default},
                     obstacles=[{"type": "circle", "center": [4.0, 3.0], "radius": 0.3}])
    assert sim.small is None and "CircleObstacle" in small.refusal(sim)
