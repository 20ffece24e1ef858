"""Behaviors (SPEC §1.3), the registry, and the controller's weighted sum (eq. 1/4).

Observations are built by hand; 12 rays 30° apart, ray j at 30·j degrees.
"""

import math
import re

import numpy as np
import pytest
import yaml
from scenario_helpers import BASE, merge, scenario

from swarmphys import (
    BehaviorParams,
    Observations,
    Simulation,
    register_behavior,
    scenario_from_data,
)
from swarmphys.core.controller import Controller, clip_speed
from swarmphys.errors import ScenarioError, SwarmphysError
from swarmphys.sensing.lidar import ray_angles
from swarmphys.spec.behaviors import (
    AvoidCollisionParams,
    KeepDistanceParams,
    MoveToGoalParams,
    avoid_collision,
    keep_distance,
    move_to_goal,
    registered_behaviors,
    unregister_behavior,
)
from swarmphys.spec.loading import load_scenario

RAYS = 12
INF = np.inf


def obs(readings=None, *, positions=None, leader=(0.0, 0.0), target=(0.0, 1.0),
        has_leader=True, ref_distance=None) -> Observations:
    """Observations for len(readings) robots; by default the goal direction is +y."""
    readings = np.atleast_2d(np.asarray(readings if readings is not None
                                        else [INF] * RAYS, dtype=float))
    n = len(readings)
    positions = np.zeros((n, 2)) if positions is None else np.asarray(positions, float)
    return Observations(
        positions=positions, velocities=np.zeros((n, 2)), readings=readings,
        ray_angles=ray_angles(readings.shape[1]),
        leader=np.broadcast_to(np.asarray(leader, float), (n, 2)).copy(),
        has_leader=np.full(n, has_leader), target=np.asarray(target, float),
        ref_distance=np.zeros(n) if ref_distance is None else np.asarray(ref_distance, float))


def ring(**hits: float) -> list[float]:
    """12 readings, inf except ``r<j>=d``."""
    out = [INF] * RAYS
    for k, d in hits.items():
        out[int(k[1:])] = d
    return out


def avoid(o, gain=0.05, mode="perpendicular"):
    return avoid_collision(o, AvoidCollisionParams(gain=gain, mode=mode))


# --- avoid_collision, perpendicular (the paper) -------------------------------------


def test_side_with_fewer_hits_wins_over_goal_direction():
    # closest ray 0 (+x) at 0.2; two more hits on its counter-clockwise side (rays 1, 2)
    # and none clockwise: turn clockwise, i.e. along −y, although the goal is +y
    v = avoid(obs(ring(r0=0.2, r1=0.4, r2=0.45), target=(0.0, 1.0)))
    np.testing.assert_allclose(v, [[0.0, -0.05 / 0.2]], atol=1e-12)


def test_fewer_hits_counter_clockwise():
    # closest ray 3 (+y) at 0.1; clockwise side (rays 0..2) holds rays 1 and 2, ccw holds 4:
    # ccw of +y is −x
    v = avoid(obs(ring(r3=0.1, r1=0.3, r2=0.3, r4=0.3), target=(1.0, -5.0)))
    np.testing.assert_allclose(v, [[-0.05 / 0.1, 0.0]], atol=1e-12)


def test_hits_counted_not_distances():
    # one very close hit clockwise vs two far hits counter-clockwise: clockwise wins
    # because it holds fewer hits (ray 0 closest at 0.1; ray 11 at 0.11; rays 1, 2 at 0.49)
    v = avoid(obs(ring(r0=0.1, r11=0.11, r1=0.49, r2=0.49)))
    np.testing.assert_allclose(v, [[0.0, -0.5]], atol=1e-12)


@pytest.mark.parametrize("target, expected_y", [((0.0, 1.0), 1.0), ((0.0, -1.0), -1.0),
                                                 ((0.3, 1.0), 1.0), ((5.0, -0.1), -1.0)])
def test_tie_broken_by_goal_direction(target, expected_y):
    # closest ray 0, one hit on each side (rays 1 and 11): choose the perpendicular
    # (+y counter-clockwise or −y clockwise) closer to the goal direction
    v = avoid(obs(ring(r0=0.25, r1=0.4, r11=0.4), target=target))
    np.testing.assert_allclose(v, [[0.0, expected_y * 0.05 / 0.25]], atol=1e-12)


def test_tie_broken_by_goal_for_a_diagonal_ray():
    # closest ray 2 (60°); perpendiculars (−sin60, cos60) ccw and (sin60, −cos60) cw;
    # goal (1, 0) is closer to the clockwise one
    v = avoid(obs(ring(r2=0.2), target=(1.0, 0.0)))
    np.testing.assert_allclose(v, [[0.25 * math.sin(math.pi / 3),
                                    -0.25 * math.cos(math.pi / 3)]], atol=1e-12)


@pytest.mark.parametrize("target, has_leader", [((1.0, 0.0), True), ((-1.0, 0.0), True),
                                                ((0.0, 1.0), False), ((0.0, 0.0), True)])
def test_exact_tie_turns_counter_clockwise(target, has_leader):
    # goal along the closest ray (or opposite), or no goal at all: both perpendiculars are
    # equally close to it → counter-clockwise of ray 0, i.e. +y
    v = avoid(obs(ring(r0=0.2), target=target, has_leader=has_leader))
    np.testing.assert_allclose(v, [[0.0, 0.25]], atol=1e-12)


def test_opposite_ray_is_on_neither_side():
    # implementation choice (even ray counts): the ray exactly opposite the closest one
    # counts for neither side. Hits on 0 (closest) and 6 only → tie → goal decides.
    v_up = avoid(obs(ring(r0=0.2, r6=0.3), target=(0.0, 1.0)))
    v_down = avoid(obs(ring(r0=0.2, r6=0.3), target=(0.0, -1.0)))
    np.testing.assert_allclose(v_up, [[0.0, 0.25]], atol=1e-12)
    np.testing.assert_allclose(v_down, [[0.0, -0.25]], atol=1e-12)


def test_closest_of_equal_readings_is_lowest_ray():
    # rays 3 and 9 both at 0.2 (one per side of each other): ray 3 is "closest";
    # ray 9 is exactly opposite → tie → goal (+x) picks clockwise of +y, which is +x
    v = avoid(obs(ring(r3=0.2, r9=0.2), target=(1.0, 0.0)))
    np.testing.assert_allclose(v, [[0.25, 0.0]], atol=1e-12)


@pytest.mark.parametrize("d, gain", [(0.5, 0.05), (0.02, 0.05), (0.3, 0.2)])
def test_magnitude_is_gain_over_distance(d, gain):
    v = avoid(obs(ring(r4=d, r5=0.5)), gain=gain)
    assert np.hypot(*v[0]) == pytest.approx(gain / d, rel=1e-12)
    # perpendicular to ray 4
    assert v[0] @ [math.cos(4 * math.pi / 6), math.sin(4 * math.pi / 6)] == \
        pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("d", [0.0, 1e-4, 1e-3])
def test_distance_floored_at_one_millimetre(d):
    v = avoid(obs(ring(r0=d)), gain=0.05)
    np.testing.assert_allclose(v, [[0.0, 0.05 / 1e-3]], rtol=1e-12)


def test_zero_without_readings_and_rows_independent():
    o = obs([[INF] * RAYS, ring(r0=0.2, r1=0.3, r2=0.3), [INF] * RAYS])
    v = avoid(o)
    np.testing.assert_array_equal(v[0], [0.0, 0.0])
    np.testing.assert_array_equal(v[2], [0.0, 0.0])
    np.testing.assert_allclose(v[1], [0.0, -0.25], atol=1e-12)


def test_no_robots_gives_empty():
    o = obs(np.empty((0, RAYS)))
    assert avoid(o).shape == (0, 2)


@pytest.mark.parametrize("k", range(RAYS))
def test_repulsive_points_away_from_closest_hit(k):
    readings = [INF] * RAYS
    readings[k] = 0.1
    readings[(k + 1) % RAYS] = 0.3
    v = avoid(obs(readings), gain=0.05, mode="repulsive")
    th = 2 * math.pi * k / RAYS
    np.testing.assert_allclose(v, [[-0.5 * math.cos(th), -0.5 * math.sin(th)]], atol=1e-12)


# --- move_to_goal --------------------------------------------------------------------


def test_move_to_goal_unit_vector_times_speed_for_every_robot():
    o = obs([[INF] * RAYS] * 3, positions=[[0, 0], [5, 5], [-1, 2]], leader=(1.0, 1.0),
            target=(4.0, 5.0))
    v = move_to_goal(o, MoveToGoalParams(speed=0.5))
    np.testing.assert_allclose(v, [[0.3, 0.4]] * 3, rtol=1e-12)


def test_move_to_goal_zero_without_leader_or_at_target():
    v = move_to_goal(obs(leader=(1.0, 1.0), target=(4.0, 5.0), has_leader=False),
                     MoveToGoalParams(speed=1.0))
    np.testing.assert_array_equal(v, [[0.0, 0.0]])
    v = move_to_goal(obs(leader=(4.0, 5.0), target=(4.0, 5.0)), MoveToGoalParams(speed=1.0))
    np.testing.assert_array_equal(v, [[0.0, 0.0]])


# --- keep_distance (eq. 2) ---------------------------------------------------------


def test_keep_distance_pulls_toward_leader_proportionally():
    # robot at (3, 4), leader at origin: D = 5, D_ref = 2 → 0.5 × 3 = 1.5 toward the leader
    o = obs(positions=[[3.0, 4.0]], leader=(0.0, 0.0), ref_distance=[2.0])
    v = keep_distance(o, KeepDistanceParams(gain=0.5))
    np.testing.assert_allclose(v, [[-0.9, -1.2]], rtol=1e-12)


def test_keep_distance_pushes_away_inside_reference_and_uses_given_distance():
    o = obs(positions=[[3.0, 4.0]], leader=(0.0, 0.0), ref_distance=[2.0])
    v = keep_distance(o, KeepDistanceParams(gain=2.0, distance=7.0))   # D_ref overrides
    np.testing.assert_allclose(v, [[2.4, 3.2]], rtol=1e-12)   # 2 × (5 − 7) = −4: 4 m/s away


def test_keep_distance_zero_at_leader_or_without_leader():
    o = obs(positions=[[0.0, 0.0]], leader=(0.0, 0.0), ref_distance=[1.0])
    np.testing.assert_array_equal(keep_distance(o, KeepDistanceParams()), [[0.0, 0.0]])
    o = obs(positions=[[3.0, 4.0]], leader=(0.0, 0.0), ref_distance=[1.0], has_leader=False)
    np.testing.assert_array_equal(keep_distance(o, KeepDistanceParams()), [[0.0, 0.0]])


def test_keep_distance_reference_is_distance_at_step_zero():
    # three robots in a line, virtual leader at the middle one: D_ref = 0.5, 0, 0.5
    sim = Simulation(scenario(robots={"count": 3, "formation": {
        "type": "line", "start": [1.0, 1.0], "end": [2.0, 1.0]}}))
    np.testing.assert_allclose(sim.ref_distance, [0.5, 0.0, 0.5], atol=1e-12)


# --- registry --------------------------------------------------------------------------


class SpinParams(BehaviorParams):
    speed: float = 0.1


def test_behavior_registered_from_python_is_usable_from_yaml(tmp_path):
    name = "test_constant_drift"

    @register_behavior(name, SpinParams)
    def drift(o, p):
        return np.tile([p.speed, 0.0], (len(o.positions), 1))

    try:
        path = tmp_path / "s.yaml"
        path.write_text(
            "arena: {size: [4.0, 2.0], walls: false}\n"
            "robots: {count: 1, formation: {type: explicit, positions: [[1.0, 1.0]]}}\n"
            f"behaviors: {{{name}: {{weight: 0.5, speed: 0.4}}}}\n")
        sc = load_scenario(path)
        assert sc.behaviors[name] == {"weight": 0.5, "speed": 0.4}
        sim = Simulation(sc)
        sim.step()
        np.testing.assert_allclose(sim.command[0], [0.2, 0.0], rtol=1e-12)
        # its parameters are validated like the built-in ones
        path.write_text(path.read_text().replace("speed: 0.4", "sped: 0.4"))
        with pytest.raises(ScenarioError, match=rf"behaviors\.{name}\.sped"):
            load_scenario(path)
    finally:
        unregister_behavior(name)
    assert name not in registered_behaviors()


def test_duplicate_behavior_name_raises():
    with pytest.raises(SwarmphysError, match="already registered"):
        register_behavior("move_to_goal")(lambda o, p: np.zeros((len(o.positions), 2)))
    assert registered_behaviors()["move_to_goal"].fn is move_to_goal


def test_unknown_behavior_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="unknown behavior 'move_to_gaol'"):
        scenario(behaviors={"move_to_gaol": {"weight": 1.0}})


# --- controller: eq. (1), clipping -------------------------------------------------


def controller(behaviors, max_speed=1.0) -> Controller:
    data = merge(BASE, {"robots": {"max_speed": max_speed}})
    data["behaviors"] = behaviors
    return Controller(scenario_from_data(data))


def test_weighted_sum_of_behaviors():
    # V_goal = 1.0 × (0, 1); V_avoid = 0.05/0.2 along −y (fewer hits clockwise of ray 0)
    c = controller({"move_to_goal": {"weight": 0.2, "speed": 1.0},
                    "avoid_collision": {"weight": 0.5, "gain": 0.05},
                    "keep_distance": {"weight": 0.0}}, max_speed=10.0)
    o = obs(ring(r0=0.2, r1=0.3, r2=0.3), positions=[[0.0, 0.0]], leader=(0.0, 0.0),
            target=(0.0, 3.0))
    np.testing.assert_allclose(c.command(o), [[0.0, 0.2 * 1.0 - 0.5 * 0.25]], atol=1e-12)


def test_weights_scale_linearly():
    o = obs(positions=[[3.0, 4.0]], leader=(0.0, 0.0), target=(0.0, 1.0), ref_distance=[2.0])
    c = controller({"keep_distance": {"weight": 0.25, "gain": 0.5}}, max_speed=10.0)
    np.testing.assert_allclose(c.command(o), [[-0.225, -0.3]], rtol=1e-12)


def test_command_clipped_to_max_speed_keeping_direction():
    c = controller({"move_to_goal": {"weight": 5.0, "speed": 1.0}}, max_speed=0.5)
    o = obs(leader=(0.0, 0.0), target=(3.0, 4.0))
    np.testing.assert_allclose(c.command(o), [[0.3, 0.4]], rtol=1e-12)
    # below the limit, untouched
    c = controller({"move_to_goal": {"weight": 0.1, "speed": 1.0}}, max_speed=0.5)
    np.testing.assert_allclose(c.command(o), [[0.06, 0.08]], rtol=1e-12)


def test_clip_speed_rows_and_zero():
    v = np.array([[3.0, 4.0], [0.0, 0.0], [0.3, 0.4], [-6.0, 8.0]])
    out = clip_speed(v, 1.0)
    np.testing.assert_allclose(out, [[0.6, 0.8], [0.0, 0.0], [0.3, 0.4], [-0.6, 0.8]])
    out = clip_speed(v, np.array([10.0, 1.0, 0.25, 5.0]))
    np.testing.assert_allclose(out, [[3.0, 4.0], [0.0, 0.0], [0.15, 0.2], [-3.0, 4.0]])


# --- the perpendicular rule against a per-robot reading of SPEC §1.3 -------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def spec_rule(readings, goal, gain):
    """SPEC §1.3 read literally, one robot at a time, sides by the sign of the cross
    product of the closest ray with each other ray."""
    rays = len(readings)
    hits = [j for j in range(rays) if math.isfinite(readings[j])]
    if not hits:
        return np.zeros(2)
    k = min(hits, key=lambda j: (readings[j], j))
    th = 2 * math.pi * k / rays
    u = np.array([math.cos(th), math.sin(th)])
    ccw_perp, cw_perp = np.array([-u[1], u[0]]), np.array([u[1], -u[0]])
    ccw = cw = 0
    for j in hits:
        a = 2 * math.pi * j / rays
        cross = u[0] * math.sin(a) - u[1] * math.cos(a)
        if cross > 1e-9:
            ccw += 1
        elif cross < -1e-9:
            cw += 1
    if ccw != cw:
        side = ccw_perp if ccw < cw else cw_perp
    else:
        side = cw_perp if cw_perp @ goal > ccw_perp @ goal else ccw_perp
    return gain / max(readings[k], 1e-3) * side


reading = st.one_of(st.just(INF), st.floats(0.0, 0.5), st.sampled_from([0.1, 0.2, 0.3]))
goal_target = st.one_of(st.sampled_from([(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, 0.0)]),
                        st.tuples(st.floats(-1, 1), st.floats(-1, 1)))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.integers(3, 16).flatmap(lambda r: st.lists(reading, min_size=r, max_size=r)),
       goal_target)
def test_perpendicular_rule_matches_the_spec_text(readings, target):
    o = obs([readings], target=target)
    got = avoid(o, gain=0.05)[0]
    want = spec_rule(readings, o.goal_direction[0], 0.05)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


# --- a behavior from Python that returns garbage fails the run cleanly --------------------


@pytest.mark.parametrize("output, words", [
    (lambda n: np.full((n, 2), np.nan), "non-finite velocity"),
    (lambda n: np.zeros(n), "shape (2,), expected (2, 2)"),
    (lambda n: np.zeros((n + 1, 2)), "shape (3, 2), expected (2, 2)"),
])
def test_bad_behavior_output_is_a_simulation_error(capsys, tmp_path, output, words):
    from swarmphys.cli import main
    from swarmphys.errors import SimulationError

    @register_behavior("test_garbage")
    def garbage(o, p):
        return output(len(o.positions))

    try:
        data = merge(BASE, {"robots": {"count": 2, "formation": {
            "type": "explicit", "positions": [[1.0, 1.0], [1.5, 1.0]]}}})
        data["behaviors"] = {"test_garbage": {"weight": 1.0}}
        sim = Simulation(scenario_from_data(data))
        with pytest.raises(SimulationError, match=r"behavior 'test_garbage'.*" + re.escape(words)):
            sim.step()
        path = tmp_path / "s.yaml"
        path.write_text(yaml.safe_dump(data))
        assert main(["run", str(path), "--headless"]) == 1
        err = capsys.readouterr().err
        assert "simulation failed: step 1: " in err and words in err
        assert "behavior 'test_garbage'" in err
    finally:
        unregister_behavior("test_garbage")
