"""The ``closing`` substep rule (swarmphys/core/physics/closing.py): its bound worked out by hand
for
pairs, chains, walls and far-apart robots; impacts under it (overtaking, a robot meeting
an obstacle at an angle, a dense crowd) overlap by at most ``max_overlap`` radii; and a
property test of the same over random impacts. The head-on tests of the overlap bound at
every impact phase run under both rules in tests/core/test_world.py."""

import math

import numpy as np
import pymunk
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scenario_helpers import explicit, scenario, simulation

from swarmphys import Simulation
from swarmphys.core.physics.closing import ClosingRule
from swarmphys.spec.behaviors import BehaviorParams, register_behavior, unregister_behavior

R = 0.1
KEPT = 0.9 ** 0.1          # default damping 0.9 over dt = 0.1 s
FIXED = "test_fixed_velocities"


class FixedParams(BehaviorParams):
    velocities: list[tuple[float, float]] = []
    """Robot k's velocity, m/s (by row of the active robots)."""


@pytest.fixture(autouse=True, scope="module")
def fixed_behavior():
    @register_behavior(FIXED, FixedParams)
    def fixed(o, p):
        return np.array(p.velocities, dtype=float)[:len(o.positions)]
    yield
    unregister_behavior(FIXED)


def driven(positions, velocities, rule="closing", steps=40, **sections):
    """A simulation whose robots are driven at fixed ``velocities`` (clipped to 5 m/s)."""
    robots = explicit(*positions, max_speed=5.0, max_force=100.0)
    robots.update(sections.pop("robots", {}))
    return simulation(robots=robots, max_steps=steps,
                      behaviors={FIXED: {"weight": 1.0, "velocities": velocities}},
                      physics={"substep_rule": rule, **sections.pop("physics", {})},
                      target={"center": [-50.0, -50.0], "radius": 0.01}, **sections)


def worst_overlaps(sim):
    """(deepest robot–robot overlap, deepest penetration into a static shape), m."""
    w = sim.world
    pos = w.positions()
    inside = pos[w.in_world]
    rr = 0.0
    for a in range(len(inside)):
        d = np.hypot(*(inside[a + 1:] - inside[a]).T)
        if len(d):
            rr = max(rr, 2 * R - d.min())
    static = 0.0
    robots = set(w.shapes)
    for i in np.flatnonzero(w.in_world):
        for hit in w.space.point_query(w.bodies[i].position, R, pymunk.ShapeFilter()):
            if hit.shape not in robots or w.bodies[w.shapes.index(hit.shape)].body_type \
                    == pymunk.Body.STATIC:
                static = max(static, R - hit.distance)
    return rr, static


def bound_of(sim, positions, velocities, command):
    rule = sim.closing
    n = rule.substeps(np.array(positions, float), np.array(velocities, float),
                      np.arange(len(command)), np.array(command, float))
    return n, rule.approach_speed


# --- the bound by hand --------------------------------------------------------------


@pytest.mark.slow
def test_a_row_moving_together_pays_only_the_minimum():
    # the example: nine robots side by side crossing at 1 m/s; nothing within reach
    rows = [(1.0, 0.4 + 0.4 * k) for k in range(9)]
    speed = driven(rows, [(1.0, 0.0)] * 9, rule="speed", steps=20,
                   arena={"size": [30.0, 4.2], "walls": False})
    closing = driven(rows, [(1.0, 0.0)] * 9, steps=20,
                     arena={"size": [30.0, 4.2], "walls": False})
    a, b = [], []
    for _ in range(19):
        speed.step()
        closing.step()
        a.append(speed.substeps)
        b.append(closing.substeps)
    assert a == [20] * len(a)                          # 2 · 1 m/s · 0.1 s / (0.1 · 0.1 m)
    assert b[0] == 20                                  # from rest, commands 1 m/s away
    assert b[1:] == [4] * (len(b) - 1)                 # physics.substeps
    assert np.allclose(closing.world.positions(), speed.world.positions(), atol=1e-6)


@pytest.mark.slow
def test_overtaking_pair_is_bounded_by_its_closing_speed():
    sim = driven([(1.0, 1.0), (1.25, 1.0)], [(1.0, 0.0), (0.3, 0.0)])
    # both at their commanded speed: each velocity stays within (1 − kept)|v| of v0
    spread = (1 - KEPT) * (1.0 + 0.3)
    # closing 0.7 m/s along the line; the line turns by at most spread · dt / r
    expected = 0.7 + 0.7 * (spread * 0.1 / R) + spread
    n, a = bound_of(sim, [(1.0, 1.0), (1.25, 1.0)], [(1.0, 0.0), (0.3, 0.0)],
                    [(1.0, 0.0), (0.3, 0.0)])
    assert a == pytest.approx(expected, rel=1e-12)
    assert n == math.ceil(expected * 0.1 / (0.1 * R)) == 8      # the speed rule: 20


@pytest.mark.slow
def test_side_by_side_at_the_same_velocity_do_not_approach():
    sim = driven([(1.0, 1.0), (1.0, 1.21)], [(1.0, 0.0), (1.0, 0.0)])
    same = [(1.0, 0.0), (1.0, 0.0)]
    # only damping can part their velocities, by (1 − kept) m/s each: they could come
    # 2 (1 − kept) · 0.1 s = 2.1 mm closer within the step; 1 cm apart, never
    assert bound_of(sim, [(1.0, 1.0), (1.0, 1.21)], same, same) == (4, 0.0)
    n, a = bound_of(sim, [(1.0, 1.0), (1.0, 1.201)], same, same)   # 1 mm apart
    assert a == pytest.approx(2 * (1 - KEPT), rel=1e-12) and n == 4


def test_robots_out_of_reach_pay_only_the_minimum():
    # head-on at 1 m/s each, 0.21 m apart: they could close 0.2 m within the step, no more
    sim = driven([(1.0, 1.0), (1.41, 1.0)], [(1.0, 0.0), (-1.0, 0.0)])
    n, a = bound_of(sim, [(1.0, 1.0), (1.41, 1.0)], [(1.0, 0.0), (-1.0, 0.0)],
                    [(1.0, 0.0), (-1.0, 0.0)])
    assert (n, a) == (4, 0.0)
    n, a = bound_of(sim, [(1.0, 1.0), (1.39, 1.0)], [(1.0, 0.0), (-1.0, 0.0)],
                    [(1.0, 0.0), (-1.0, 0.0)])
    assert (n, a) == (20, 2.0)                         # within reach: as the speed rule


def test_a_chain_of_three_pays_the_speed_rule_of_the_chain():
    # a push can pass along touching robots: three in a row, the last at 0.5 m/s
    pos = [(1.0, 1.0), (1.2, 1.0), (1.4, 1.0)]
    sim = driven(pos, [(0.0, 0.0), (0.0, 0.0), (-0.5, 0.0)])
    n, a = bound_of(sim, pos, [(0.0, 0.0), (0.0, 0.0), (-0.5, 0.0)],
                    [(0.0, 0.0), (0.0, 0.0), (-0.5, 0.0)])
    assert a == 1.0 and n == 10                        # 2 · 0.5 m/s


def test_a_robot_near_a_wall_is_bounded_by_its_speed():
    # gliding along the border 5 mm off it at 1 m/s: it could turn into it within the step
    sim = driven([(1.0, 0.105)], [(1.0, 0.0)], arena={"size": [4.0, 2.0], "walls": True})
    n, a = bound_of(sim, [(1.0, 0.105)], [(1.0, 0.0)], [(1.0, 0.0)])
    assert (n, a) == (10, 1.0)                         # 1 m/s · 0.1 s / (0.1 · 0.1 m)
    n, a = bound_of(sim, [(1.0, 1.0)], [(1.0, 0.0)], [(1.0, 0.0)])
    assert (n, a) == (4, 0.0)                          # 0.9 m from every wall


def test_static_robots_count_as_static_shapes():
    # robot 1 failed: a static circle; robot 0 heads for it at 1 m/s, 5 cm away
    sim = driven([(1.0, 1.0), (1.25, 1.0)], [(1.0, 0.0), (0.0, 0.0)],
                 faults=[{"step": 0, "robot": 1, "kind": "fail"}])
    sim.step()
    pos = sim.world.positions().copy()
    pos[0] = (1.0, 1.0)
    n, a = bound_of(sim, pos, [(1.0, 0.0), (0.0, 0.0)], [(1.0, 0.0)])
    assert (n, a) == (10, 1.0)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0.2, 1.8), st.floats(0.2, 1.8), st.floats(-2, 2),
                          st.floats(-2, 2), st.floats(-2, 2), st.floats(-2, 2)),
                min_size=1, max_size=12))
def test_closing_never_takes_more_substeps_than_speed(robots):
    sc = scenario(robots=explicit((1.0, 1.0)), arena={"size": [2.0, 2.0], "walls": True},
                  physics={"substep_rule": "closing"})
    rule = ClosingRule(sc, Simulation(sc).world)
    pos = np.array([r[:2] for r in robots])
    vel = np.array([r[2:4] for r in robots])
    cmd = np.array([r[4:] for r in robots])
    n = rule.substeps(pos, vel, np.arange(len(robots)), cmd)
    fastest = max(math.hypot(x, y) for x, y in [*vel.tolist(), *cmd.tolist()])  # the speed rule
    assert sc.physics.substeps <= n <= sc.substeps(fastest)


# --- impacts under the rule -----------------------------------------------------------


@pytest.mark.parametrize("phase", np.linspace(0.0, 0.05, 6))
def test_overtaking_robot_overlaps_less_than_the_bound_at_every_phase(phase):
    sim = driven([(1.0, 1.0), (1.6 + phase, 1.0)], [(1.0, 0.0), (0.3, 0.0)], steps=30,
                 arena={"size": [8.0, 2.0], "walls": False})
    worst, most = 0.0, 0
    while sim.step():
        worst = max(worst, worst_overlaps(sim)[0])
        most = max(most, sim.substeps)
    assert sim.collisions.counts()["robot_robot"]["events"] >= 1
    assert worst <= 0.1 * R
    assert most <= 10                                   # the speed rule: 20 throughout


@pytest.mark.parametrize("phase", [0.0, 0.013, 0.037])
@pytest.mark.parametrize("obstacle", [
    {"type": "circle", "center": [2.0, 1.0], "radius": 0.3},
    {"type": "box", "center": [2.0, 1.0], "size": [0.4, 0.6], "angle": 0.4},
    {"type": "wall", "points": [[2.0, 0.2], [2.3, 1.8]], "thickness": 0.02}])
@pytest.mark.parametrize("angle", [0.0, 0.5, 1.0])
def test_robot_meeting_an_obstacle_at_an_angle_stays_out_of_it(angle, obstacle, phase):
    v = (math.cos(angle) * 1.5, math.sin(angle) * 1.5)
    start = (2.0 - 0.9 * math.cos(angle) - phase, 1.0 - 0.9 * math.sin(angle))
    sim = driven([start], [v], steps=15, obstacles=[obstacle])
    worst = 0.0
    while sim.step():
        worst = max(worst, worst_overlaps(sim)[1])
    counts = sim.collisions.counts()
    assert counts["robot_obstacle"]["events"] + counts["robot_wall"]["events"] >= 1
    assert worst <= 0.1 * R


@pytest.mark.parametrize("rule", ["speed", "closing"])
def test_dense_crowd_converging_stays_within_the_bound(rule):
    # 25 robots 5 mm apart, each driven toward the centre at up to 1.4 m/s
    pos = [(1.0 + 0.205 * i, 1.0 + 0.205 * j) for i in range(5) for j in range(5)]
    c = np.mean(pos, axis=0)
    vel = [tuple(0.7 * (c - p)) for p in np.array(pos)]
    sim = driven(pos, vel, rule=rule, steps=25, arena={"size": [3.0, 3.0], "walls": True})
    worst = [0.0, 0.0]
    while sim.step():
        worst = np.maximum(worst, worst_overlaps(sim))
    assert worst[0] <= 0.1 * R and worst[1] <= 0.1 * R


# --- property: random impacts ---------------------------------------------------------


SLOTS = [(0.4 + 0.44 * i, 0.3 + 0.46 * j) for i in range(6) for j in range(4)
         if math.dist((0.4 + 0.44 * i, 0.3 + 0.46 * j), (1.5, 1.0)) > 0.45]
"""Starting places 0.44 m apart or more, clear of the obstacle at (1.5, 1)."""


@st.composite
def impacts(draw):
    """Two to five robots driven at random velocities into each other and random shapes."""
    slots = draw(st.lists(st.sampled_from(range(len(SLOTS))), min_size=2, max_size=5,
                          unique=True))
    pos, vel = [], []
    for k in slots:
        x, y = SLOTS[k]
        pos.append((x + draw(st.floats(-0.1, 0.1)), y + draw(st.floats(-0.1, 0.1))))
        speed, angle = draw(st.floats(0.0, 3.0)), draw(st.floats(-math.pi, math.pi))
        vel.append((speed * math.cos(angle), speed * math.sin(angle)))
    obstacle = draw(st.sampled_from([
        [], [{"type": "circle", "center": [1.5, 1.0], "radius": 0.2}],
        [{"type": "box", "center": [1.5, 1.0], "size": [0.3, 0.2], "angle": 0.7}]]))
    overlap = draw(st.sampled_from([0.1, 0.2, 0.5]))
    return pos, vel, obstacle, overlap


@pytest.mark.slow  # 0.6 s warm (testing.md's 0.4 s rule)
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.large_base_example, HealthCheck.too_slow])
@given(impacts())
def test_penetration_never_exceeds_max_overlap_under_closing(case):
    pos, vel, obstacles, overlap = case
    sim = driven(pos, vel, steps=12, obstacles=obstacles, physics={"max_overlap": overlap},
                 arena={"size": [3.0, 2.0], "walls": True})
    while sim.step():
        rr, static = worst_overlaps(sim)
        assert rr <= overlap * R, f"robots overlap by {rr / R:.3f} r"
        assert static <= overlap * R, f"a robot is {static / R:.3f} r inside a shape"


def test_the_default_rule_leaves_the_scenario_data_and_hash_as_before():
    from swarmphys import scenario_from_data

    sc = scenario()
    assert "substep_rule" not in sc.to_data()["physics"]    # data and hash as before the key
    assert sc.physics.substep_rule == "speed"
    closing = scenario(physics={"substep_rule": "closing"})
    assert closing.to_data()["physics"]["substep_rule"] == "closing"
    assert closing.digest() != sc.digest()
    for s in (sc, closing):
        assert scenario_from_data(s.to_data()) == s


def _two_radii(contacts: str, rule: str):
    west = {"count": 2, "name": "west", "radius": 0.1, "max_speed": 0.6,
            "formation": {"type": "explicit", "positions": [[0.5, 1.0], [0.5, 1.4]]},
            "target": {"center": [3.5, 1.0], "radius": 0.3}}
    east = {"count": 2, "name": "east", "radius": 0.2, "mass": 3.0, "max_speed": 0.4,
            "formation": {"type": "explicit", "positions": [[3.5, 1.0], [3.5, 1.5]]},
            "target": {"center": [0.5, 1.0], "radius": 0.3}}
    return scenario(robots=[west, east], max_steps=120,
                    physics={"contacts": contacts, "substep_rule": rule},
                    behaviors={"avoid_collision": {"weight": 1.0, "gain": 0.002},
                               "move_to_goal": {"weight": 1.0, "speed": 0.5}})


@pytest.mark.slow
def test_kinematic_contacts_ignore_the_closing_rule_for_groups_of_two_radii():
    from swarmphys.errors import ScenarioError

    with pytest.raises(ScenarioError, match="one radius and one mass"):
        _two_radii("rigid", "closing")              # the rigid bound needs one radius
    runs = [Simulation(_two_radii("kinematic", rule), record_trajectory=True)
            for rule in ("closing", "speed")]
    for sim in runs:
        sim.run()
    a, b = (sim.trajectory.arrays() for sim in runs)
    assert runs[0].steps == runs[1].steps and runs[0].collisions.events
    assert all(a[k].tobytes() == b[k].tobytes() for k in b)
    assert [e.step for e in runs[0].collisions.events] == \
        [e.step for e in runs[1].collisions.events]
