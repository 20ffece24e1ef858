"""Collision events, episodes, debounce and crashes (SPEC §1.6).

The Python post_solve runs only while a begun contact waits for its impulse;
events come out exactly as with post_solve on for every touching pair."""

import csv
from dataclasses import asdict
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from pymunk import Vec2d
from scenario_helpers import explicit, simulation

from swarmphys import BehaviorParams, Simulation, Status, load_scenario, register_behavior
from swarmphys.core.records.events import CATEGORIES, CollisionEvent, CollisionRecorder
from swarmphys.output.events import EventStream
from swarmphys.spec.behaviors import unregister_behavior

R = 0.1


class ToLineParams(BehaviorParams):
    x: float = 1.5
    speed: float = 1.0


@pytest.fixture(scope="module", autouse=True)
def to_line():
    """``to_line``: every robot drives along x toward the line x = ``x`` at ``speed``;
    a robot on the line stays put."""

    @register_behavior("to_line", ToLineParams)
    def fn(obs, p):
        v = np.zeros((len(obs.positions), 2))
        v[:, 0] = p.speed * np.sign(p.x - obs.positions[:, 0])
        return v

    yield
    unregister_behavior("to_line")


def converge(positions, steps=30, speed=1.0, robots=None, x=1.5, **extra):
    """Robots at ``positions`` drive toward x = ``x`` at ``speed`` (1 m/s: 2 m/s head-on)."""
    return simulation(robots=explicit(*positions, **(robots or {})),
                      behaviors={"to_line": {"weight": 1.0, "speed": speed, "x": x}},
                      max_steps=steps, **extra)


def test_head_on_gives_one_event_with_its_fields():
    sim = converge([(1.0, 1.0), (2.0, 1.0)]).run()
    ev = sim.collisions.events
    assert len(ev) == 1
    e = ev[0]
    assert (e.category, e.robot, e.other, e.episode, e.crash) == \
        ("robot_robot", 0, "robot:1", 0, False)
    # they meet after (1.0 − 0.2) / 2 m/s ≈ 0.4 s plus the acceleration: during step 5
    assert e.step == 5
    assert e.normal_speed == pytest.approx(2.0, rel=0.02)   # each robot at 1 m/s
    assert e.impulse > 0
    assert e.x == pytest.approx(1.5, abs=0.1 * R) and e.y == pytest.approx(1.0, abs=1e-6)
    assert sim.collisions.counts() == {
        "robot_robot": {"events": 1, "episodes": 1},
        "robot_obstacle": {"events": 0, "episodes": 0},
        "robot_wall": {"events": 0, "episodes": 0}}


def test_normal_speed_follows_the_approach_speed():
    sim = converge([(1.0, 1.0), (2.0, 1.0)], speed=0.3).run()
    assert sim.collisions.events[0].normal_speed == pytest.approx(0.6, rel=0.02)


def test_obstacle_contact_is_robot_obstacle():
    # driven toward x = 3, beyond the circle: pressed against it once
    sim = converge([(1.0, 1.0)], x=3.0, obstacles=[{"type": "circle", "center": [1.8, 1.0],
                                                    "radius": 0.2}]).run()
    ev = sim.collisions.events
    assert [(e.category, e.other) for e in ev] == [("robot_obstacle", "obstacle:0")]
    assert ev[0].normal_speed == pytest.approx(1.0, rel=0.02)


def test_crash_disables_exactly_the_robots_involved():
    # robots 0 and 1 meet head-on at 2 m/s; robot 2 sits on the line x = 1.5, untouched
    sim = converge([(1.0, 1.0), (2.0, 1.0), (1.5, 1.7)], steps=15,
                   collisions={"crash_speed": 0.5})
    sim.run()
    assert list(sim.status) == [Status.CRASHED, Status.CRASHED, Status.ACTIVE]
    assert sim.crashes == [{"step": 5, "robot": 0}, {"step": 5, "robot": 1}]
    assert [e.crash for e in sim.collisions.events] == [True]
    # crashed robots no longer actuate and stay in the world as obstacles
    assert sim.world.joints[0] is None and sim.world.joints[1] is None
    assert sim.world.in_world.all()
    # they left the swarm: the virtual leader is robot 2 alone
    np.testing.assert_allclose(sim.leader_position, sim.positions[2], atol=1e-12)
    pos = sim.positions.copy()
    for _ in range(3):
        sim.step()
    np.testing.assert_array_equal(sim.positions[:2], pos[:2])


def test_crash_into_a_failed_robot_crashes_only_the_moving_one():
    sim = converge([(1.0, 1.0), (2.0, 1.0)], x=3.0, collisions={"crash_speed": 0.5},
                   faults=[{"step": 0, "robot": 1, "kind": "fail"}])
    sim.run()
    assert list(sim.status) == [Status.CRASHED, Status.FAILED]
    assert sim.crashes == [{"step": sim.collisions.events[0].step, "robot": 0}]
    assert sim.collisions.events[0].normal_speed == pytest.approx(1.0, rel=0.02)


def test_no_crash_below_crash_speed():
    sim = converge([(1.0, 1.0), (2.0, 1.0)], collisions={"crash_speed": 2.5}).run()
    assert list(sim.status) == [Status.ACTIVE, Status.ACTIVE]
    assert sim.crashes == [] and not sim.collisions.events[0].crash


def test_wall_crash_crashes_only_the_robot():
    sim = converge([(1.0, 1.0)], obstacles=[{"type": "wall", "points": [[1.5, 0.0],
                                                                        [1.5, 2.0]]}],
                   collisions={"crash_speed": 0.5}, steps=10)
    sim.run()
    assert sim.status[0] == Status.CRASHED
    assert sim.end_reason == "all_done"
    e = sim.collisions.events
    assert [(x.category, x.crash) for x in e] == [("robot_wall", True)]


def test_bouncing_robots_are_one_episode_with_debounce():
    # fully elastic robots pulled together bounce apart and meet again every ~2 steps
    bouncy = {"elasticity": 1.0}
    db5 = converge([(1.0, 1.0), (2.0, 1.0)], steps=40, robots=bouncy,
                   collisions={"debounce_steps": 5}).run()
    db0 = converge([(1.0, 1.0), (2.0, 1.0)], steps=40, robots=bouncy,
                   collisions={"debounce_steps": 0}).run()
    n = len(db5.collisions.events)
    assert n >= 5
    assert db5.collisions.counts()["robot_robot"] == {"events": n, "episodes": 1}
    assert {e.episode for e in db5.collisions.events} == {0}
    # without debounce each bounce that separated during an earlier step is a new episode
    assert len(db0.collisions.events) == n
    assert db0.collisions.counts()["robot_robot"]["episodes"] > n // 2


# --- the recorder's bookkeeping, with hand-made arbiters ---------------------------


@pytest.fixture
def recorder():
    """A recorder on a world with two robots, a circle obstacle and a two-segment wall."""
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.5)),
                     obstacles=[{"type": "circle", "center": [3.0, 1.0], "radius": 0.2},
                                {"type": "wall", "points": [[0.5, 0.2], [0.5, 1.8],
                                                            [0.3, 1.9]]}])
    rec = CollisionRecorder(sim.world, debounce_steps=3, crash_speed=1.0)
    return rec, sim.world


def arbiter(a, b, normal=(1.0, 0.0)):
    return SimpleNamespace(shapes=(a, b), normal=Vec2d(*normal),
                           contact_point_set=SimpleNamespace(points=[]),
                           is_first_contact=True, total_impulse=Vec2d(0.3, 0.4))


def touch(rec, arb, begin, end):
    rec.step = begin
    rec.begin(arb, None, None)
    rec.post_solve(arb, None, None)
    rec.step = end
    rec.separate(arb, None, None)


def test_debounce_merges_begins_within_debounce_steps_of_separation(recorder):
    rec, w = recorder
    arb = arbiter(w.shapes[0], w.shapes[1])
    touch(rec, arb, 1, 2)
    touch(rec, arb, 5, 6)      # 3 steps after separating: same episode
    touch(rec, arb, 10, 10)    # 4 steps after: a new one
    touch(rec, arb, 10, 11)    # 0 steps after: same
    assert [e.episode for e in rec.events] == [0, 0, 1, 1]
    assert rec.counts()["robot_robot"] == {"events": 4, "episodes": 2}
    assert [e.impulse for e in rec.events] == [pytest.approx(0.5)] * 4


def test_pairs_are_independent_and_unordered(recorder):
    rec, w = recorder
    touch(rec, arbiter(w.shapes[0], w.shapes[1]), 1, 2)
    touch(rec, arbiter(w.shapes[1], w.shapes[0]), 3, 3)     # same pair, either order
    touch(rec, arbiter(w.shapes[0], w.obstacle_shapes[0][0]), 3, 4)
    touch(rec, arbiter(w.shapes[1], w.obstacle_shapes[0][0]), 3, 4)
    assert [(e.robot, e.other, e.episode) for e in rec.events] == [
        (0, "robot:1", 0), (0, "robot:1", 0), (0, "obstacle:0", 1), (1, "obstacle:0", 2)]
    assert rec.counts()["robot_obstacle"] == {"events": 2, "episodes": 2}


def test_touching_two_segments_of_one_wall_is_one_episode(recorder):
    # a robot in the wall's corner touches both segments; it has left the wall only when
    # it has left both
    rec, w = recorder
    seg1, seg2 = w.obstacle_shapes[1]
    a1, a2 = arbiter(w.shapes[0], seg1), arbiter(w.shapes[0], seg2)
    rec.step = 1
    rec.begin(a1, None, None)
    rec.begin(a2, None, None)
    rec.separate(a1, None, None)
    rec.step = 9
    rec.begin(a1, None, None)        # still touching seg2: same episode, however late
    rec.separate(a1, None, None)
    rec.separate(a2, None, None)
    rec.step = 13
    rec.begin(a2, None, None)        # 4 > 3 steps after leaving the wall: new episode
    assert [(e.other, e.episode) for e in rec.events] == [("wall:1", 0)] * 3 + [("wall:1", 1)]
    assert rec.counts()["robot_wall"] == {"events": 4, "episodes": 2}


def test_crash_flags_from_relative_normal_speed(recorder):
    rec, w = recorder
    w.bodies[1].velocity = (0.0, -1.5)       # robot 1 falls onto robot 0 along −y
    rec.step = 1
    rec.begin(arbiter(w.shapes[0], w.shapes[1], normal=(0.0, 1.0)), None, None)
    w.bodies[1].velocity = (0.9, 0.0)        # moving along x, 0.9 < 1.0 toward the circle
    rec.begin(arbiter(w.shapes[1], w.obstacle_shapes[0][0]), None, None)
    w.bodies[1].velocity = (1.0, 0.0)        # exactly crash_speed: does not exceed it
    rec.begin(arbiter(w.shapes[1], w.obstacle_shapes[0][0]), None, None)
    assert [(e.normal_speed, e.crash) for e in rec.events] == [(1.5, True), (0.9, False),
                                                               (1.0, False)]
    assert rec.crash_pending == {0, 1}


def test_events_csv_has_one_row_per_event(tmp_path, recorder):
    rec, w = recorder
    touch(rec, arbiter(w.shapes[0], w.shapes[1]), 1, 2)
    touch(rec, arbiter(w.shapes[1], w.obstacle_shapes[0][0]), 4, 5)
    path = tmp_path / "events.csv"
    with EventStream(str(path)) as stream:
        stream.write([asdict(e) for e in rec.events])
    rows = list(csv.DictReader(path.open()))
    assert [r["other"] for r in rows] == ["robot:1", "obstacle:0"]
    assert list(rows[0]) == list(CollisionEvent.__dataclass_fields__)
    assert rows[1]["step"] == "4" and rows[1]["category"] in CATEGORIES


def test_an_error_inside_a_collision_callback_stops_the_run(monkeypatch):
    # pymunk calls handlers through cffi, which would print the error and go on
    def broken(self, arb, space, data):
        raise KeyboardInterrupt  # e.g. Ctrl-C landing while a contact begins

    monkeypatch.setattr(CollisionRecorder, "begin", broken)
    sim = converge([(1.0, 1.0), (2.0, 1.0)])
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    assert sim.steps == 5  # the step of the first contact (see the head-on test above)


SQUARE9 = Path(__file__).resolve().parents[2] / "tests" / "data" / "square9_v1.yaml"
"""Fast robots that push into the obstacle and each other without crashing: many impulses."""


def events():
    sc = load_scenario(SQUARE9, ["behaviors.avoid_collision.weight=6",
                                 "behaviors.move_to_goal.weight=3", "max_steps=600"])
    sim = Simulation(sc)
    return [vars(e) for e in sim.run().collisions.events], sim


def test_impulses_equal_with_post_solve_always_on(monkeypatch):
    fast, sim = events()
    assert not sim.collisions.watching_impulses       # switched off again once resolved
    assert sum(e["impulse"] > 0 for e in fast) > 10

    # the reference: once switched on (at the first begin), post_solve never goes off
    monkeypatch.setattr(CollisionRecorder, "keep_watching_impulses", True)
    slow, _ = events()
    assert slow == fast
