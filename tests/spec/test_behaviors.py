"""Behaviors (SPEC §1.3) and the registry.

Observations are built by hand; 12 rays 30° apart, ray j at 30·j degrees.
"""

import math

import numpy as np
import pytest
from observation_helpers import INF, RAYS, obs, ring
from scenario_helpers import scenario

from swarmphys import (
    BehaviorParams,
    Observations,
    Simulation,
    register_behavior,
)
from swarmphys.behaviors.builtin import (
    AvoidCollisionParams,
    KeepDistanceParams,
    MoveToGoalParams,
    avoid_collision,
    keep_distance,
    move_to_goal,
)
from swarmphys.errors import ScenarioError, SwarmphysError
from swarmphys.spec.behaviors import (
    registered_behaviors,
    unregister_behavior,
)
from swarmphys.spec.loading import load_scenario


def avoid(o, gain=0.05, mode="perpendicular"):
    return avoid_collision(o, AvoidCollisionParams(gain=gain, mode=mode))


# --- avoid_collision, perpendicular (the paper) -------------------------------------


@pytest.mark.slow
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


# --- the perpendicular rule against a per-robot reading of SPEC §1.3 -------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def spec_rule(readings, goal, gain, angles=None, heading=0.0):
    """SPEC §1.3 read literally, one robot at a time, sides by the sign of the cross
    product of the closest ray with each other ray; ray j at ``heading + angles[j]``
    (by default 2πj / R)."""
    rays = len(readings)
    if angles is None:
        angles = [2 * math.pi * j / rays for j in range(rays)]
    hits = [j for j in range(rays) if math.isfinite(readings[j])]
    if not hits:
        return np.zeros(2)
    k = min(hits, key=lambda j: (readings[j], j))
    th = heading + angles[k]
    u = np.array([math.cos(th), math.sin(th)])
    ccw_perp, cw_perp = np.array([-u[1], u[0]]), np.array([u[1], -u[0]])
    ccw = cw = 0
    for j in hits:
        a = heading + angles[j]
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


@pytest.mark.slow
@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.integers(3, 16).flatmap(lambda r: st.lists(reading, min_size=r, max_size=r)),
       goal_target)
def test_perpendicular_rule_matches_the_spec_text(readings, target):
    o = obs([readings], target=target)
    got = avoid(o, gain=0.05)[0]
    want = spec_rule(readings, o.goal_direction[0], 0.05)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


# --- a robot-frame lidar and a partial field of view ---------------------------------


def front_obs(readings, heading, target=(0.0, 1.0), rays=5):
    """One robot with a front lidar over [−90°, 90°] of its heading (rays 45° apart for 5)."""
    from swarmphys.spec.scenario import Lidar

    angles = Lidar(rays=rays, frame="robot", angle_start=-math.pi / 2,
                   angle_end=math.pi / 2).ray_angles()
    o = obs([readings], target=target)
    return Observations(**{**o.__dict__, "ray_angles": angles,
                           "headings": np.array([heading])})


@pytest.mark.parametrize("heading, expected", [
    (0.0, (0.0, -0.25)),              # heading +x: obstacle ahead and to the left → right (−y)
    (math.pi / 2, (0.25, 0.0)),       # heading +y: right of it is +x
    (math.pi, (0.0, 0.25)),           # heading −x: right of it is +y
])
def test_front_lidar_turns_away_from_the_side_with_more_hits(heading, expected):
    # closest ray straight ahead (ray 2, 0°), two more hits on its left (rays 3, 4)
    o = front_obs([INF, INF, 0.2, 0.3, 0.4], heading)
    np.testing.assert_allclose(avoid(o, gain=0.05)[0], expected, atol=1e-12)


def test_front_lidar_with_the_closest_ray_on_an_edge():
    # closest is the −90° edge (ray 0, pointing −y at heading 0); the other hits lie
    # counter-clockwise of it, the clockwise side is out of view and holds none: turn
    # clockwise of −y, i.e. toward −x (away from what it sees)
    o = front_obs([0.1, 0.3, 0.3, INF, INF], 0.0)
    np.testing.assert_allclose(avoid(o, gain=0.05)[0], (-0.5, 0.0), atol=1e-12)


def test_edges_of_a_half_circle_are_on_neither_side():
    # rays 0 (−90°) and 4 (+90°) lie on one line: a tie, broken by the goal direction
    for target, expected_x in (((1.0, 0.0), 0.5), ((-1.0, 0.0), -0.5)):
        o = front_obs([0.1, INF, INF, INF, 0.2], 0.0, target=target)
        np.testing.assert_allclose(avoid(o, gain=0.05)[0], (expected_x, 0.0), atol=1e-12)


def test_heading_zero_gives_the_world_frame_bit_for_bit():
    rng = np.random.default_rng(5)
    readings = np.where(rng.random((40, 12)) < 0.4, rng.uniform(0, 0.5, (40, 12)), INF)
    world = obs(readings, target=(0.3, 0.8))
    robot = Observations(**{**world.__dict__, "headings": np.zeros(40)})
    for mode in ("perpendicular", "repulsive"):
        assert avoid(robot, mode=mode).tobytes() == avoid(world, mode=mode).tobytes()


def index_rule(readings, goal, gain):
    """The full-circle rule as it was written before fields of view: a ray is
    counter-clockwise of k when its index offset is in (0, R/2), clockwise in (R/2, R)."""
    rays = len(readings)
    ang = 2 * np.pi * np.arange(rays) / rays
    cos_ray, sin_ray = np.cos(ang), np.sin(ang)
    k = int(np.argmin(readings))
    d = readings[k]
    if not math.isfinite(d):
        return np.zeros(2)
    mag = gain / max(d, 1e-3)
    ccw = sum(1 for j in range(rays) if math.isfinite(readings[j])
              and 0 < (j - k) % rays and 2 * ((j - k) % rays) < rays)
    cw = sum(1 for j in range(rays) if math.isfinite(readings[j])
             and 2 * ((j - k) % rays) > rays)
    px, py = -sin_ray[k], cos_ray[k]
    side = -1.0 if px * goal[0] + py * goal[1] < 0 else 1.0
    side = 1.0 if ccw < cw else -1.0 if cw < ccw else side
    return np.array([mag * (side * px), mag * (side * py)])


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(1, 60).flatmap(lambda r: st.lists(reading, min_size=r, max_size=r)),
       goal_target)
def test_cross_product_sides_equal_the_index_rule_for_a_full_circle(readings, target):
    o = obs([readings], target=target)
    got = avoid(o, gain=0.05)[0]
    want = index_rule(np.array(readings), o.goal_direction[0], 0.05)
    assert got.tobytes() == want.tobytes()


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(2, 16).flatmap(lambda r: st.lists(reading, min_size=r, max_size=r)),
       goal_target, st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi),
       st.floats(0.3, 2 * math.pi))
def test_perpendicular_rule_in_the_robot_frame_matches_the_spec_text(readings, target,
                                                                     heading, start, width):
    from swarmphys.spec.scenario import Lidar

    angles = Lidar(rays=len(readings), frame="robot", angle_start=start,
                   angle_end=start + width).ray_angles()
    o = obs([readings], target=target)
    o = Observations(**{**o.__dict__, "ray_angles": angles, "headings": np.array([heading])})
    got = avoid(o, gain=0.05)[0]
    want = spec_rule(readings, o.goal_direction[0], 0.05, list(angles), heading)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


# --- behaviors from Python get read-only observations (issue 23) -------------------
# Writing in place into obs.target moved crowd100's target; into obs.ray_angles it
# rotated the lidar; into obs.ray_directions (a cache shared by the process) it changed
# the next clean square9 run from 1,284 steps to 971.

FIELDS = ["positions", "velocities", "readings", "ray_angles", "leader", "has_leader",
          "target", "ref_distance", "ray_directions", "goal_direction", "goals"]


def _clean_square9() -> tuple:
    from swarmphys import Simulation

    sim = Simulation(load_scenario("square9")).run()
    return sim.steps, sim.positions.tobytes(), sim.end_reason


@pytest.mark.slow
@pytest.mark.parametrize("field", FIELDS)
def test_a_behavior_that_writes_into_its_observations_is_stopped_and_changes_nothing(field):
    from swarmphys import Simulation, SimulationError

    clean = _clean_square9()
    name = f"writes_{field}"

    @register_behavior(name, BehaviorParams)
    def writes(o, p):
        a = getattr(o, field)
        for part in a if isinstance(a, tuple) else (a,):
            part[...] = 0.123
        return np.zeros((len(o.positions), 2))

    overrides = [f"behaviors.{name}.weight=1"]
    if field == "goals":   # only set with waypoints: groups.yaml's first group has them
        overrides = [f"behaviors.{name}.weight=1", "robots.0.waypoints=[[4.0, 3.0]]"]
    try:
        sim = Simulation(load_scenario("groups" if field == "goals" else "square9",
                                       overrides))
        assert sim.begin_step()   # sensed: the very arrays the behaviors get views of
        parts = sim.sensed if isinstance(sim.sensed, tuple) else (sim.sensed,)
        targets = [np.array(part.target) for part in parts]
        angles = sim.lidar.angles.copy()
        with pytest.raises(SimulationError, match=rf"behavior '{name}' wrote into its "
                                                  r"observations \(.*read-only"):
            sim.run()
        assert sim.steps == 0
        assert [part.target.tobytes() for part in parts] == [t.tobytes() for t in targets]
        assert sim.lidar.angles.tobytes() == angles.tobytes()
    finally:
        unregister_behavior(name)
    assert _clean_square9() == clean     # nothing shared was changed


@pytest.mark.slow
def test_read_only_observations_are_views_and_the_built_ins_see_the_same_numbers():
    o = obs(ring(r0=0.2, r3=0.4), target=(1.0, 0.0))
    frozen = o.read_only()
    assert frozen.read_only() is frozen
    for f in ("positions", "readings", "target", "ray_angles"):
        a, b = getattr(o, f), getattr(frozen, f)
        assert not b.flags.writeable and np.shares_memory(a, b)
        assert a.flags.writeable            # the run's own array stays its own
    assert not frozen.ray_directions[0].flags.writeable
    assert frozen.goal_direction.tobytes() == o.goal_direction.tobytes()
    p = AvoidCollisionParams()
    assert avoid_collision(frozen, p).tobytes() == avoid_collision(o, p).tobytes()
