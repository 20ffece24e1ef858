"""The readings of the paper (docs/reference/model.md, "Readings of the paper"): each key
changes what it should on a hand-made world, numbers worked out here by hand, and its
default changes nothing (the scenario's data, hash and numbers stay those of before)."""

import dataclasses
import json
import math

import numpy as np
import pytest
from observation_helpers import obs, ring
from scenario_helpers import BASE, explicit, merge, scenario

from swarmphys import Simulation, Status, load_scenario, scenario_from_data
from swarmphys.behaviors.builtin import AvoidCollisionParams, avoid_collision
from swarmphys.core.paths import small
from swarmphys.core.swarm.controller import Controller
from swarmphys.errors import ScenarioError, SwarmphysError
from swarmphys.output.report import build_report
from swarmphys.sensing.observations import rays_wrap
from swarmphys.spec.catalog import builtin_path
from swarmphys.spec.scenario import Lidar

GAIN = 0.05
DEG = math.pi / 180


def avoid(o, **params):
    return avoid_collision(o, AvoidCollisionParams(gain=GAIN, **params))


def ranged(o, lidar_range=0.5):
    return dataclasses.replace(o, lidar_range=lidar_range)


# --- behaviors.avoid_collision.falloff ----------------------------------------------------

# closest ray 0 (+x) at 0.2 m, two more hits counter-clockwise: turn clockwise (−y)
THREE = ring(r0=0.2, r1=0.4, r2=0.45)


@pytest.mark.parametrize(("falloff", "speed"), [
    ("inverse", GAIN / 0.2),                         # 0.25 m/s
    ("inverse_square", GAIN / 0.2**2),               # 1.25 m/s
    ("linear", 4 * GAIN * (0.5 - 0.2) / 0.5**2),     # 0.24 m/s
])
def test_falloff_sets_the_magnitude_only(falloff, speed):
    v = avoid(ranged(obs(THREE)), falloff=falloff)
    np.testing.assert_allclose(v, [[0.0, -speed]], atol=1e-15)


def test_linear_is_the_tangent_of_gain_over_d_at_mid_range_and_zero_at_the_range():
    r = 0.5
    for d, expected in [(r / 2, GAIN / (r / 2)), (r, 0.0), (0.4, 4 * GAIN * 0.1 / r**2)]:
        v = avoid(ranged(obs(ring(r0=d)), r), falloff="linear", mode="repulsive")
        np.testing.assert_allclose(v, [[-expected, 0.0]], atol=1e-15)
    # the slope at mid-range is −gain / (r/2)², that of gain / d
    h = 1e-6
    a = avoid(ranged(obs(ring(r0=r / 2 - h)), r), falloff="linear", mode="repulsive")[0, 0]
    b = avoid(ranged(obs(ring(r0=r / 2 + h)), r), falloff="linear", mode="repulsive")[0, 0]
    assert (-b + a) / (2 * h) == pytest.approx(-GAIN / (r / 2) ** 2, rel=1e-6)


def test_linear_needs_the_lidar_range():
    with pytest.raises(SwarmphysError, match="lidar's range"):
        avoid(obs(THREE), falloff="linear")


def test_the_readings_floor_at_a_millimetre():
    v = avoid(ranged(obs(ring(r0=1e-5))), falloff="inverse_square", mode="repulsive")
    np.testing.assert_allclose(v, [[-GAIN / 1e-6, 0.0]], rtol=1e-15)


# --- behaviors.avoid_collision.rays ----------------------------------------------------------


def test_sum_adds_every_hit_rays_vector_turned_to_the_closest_rays_side():
    d = {0: 0.2, 1: 0.4, 2: 0.45}
    v = avoid(obs(THREE), rays="sum")
    # side −1 (clockwise) for every ray: (gain/d) · (sin θ, −cos θ)
    expected = [sum(GAIN / dj * math.sin(30 * j * DEG) for j, dj in d.items()),
                sum(-GAIN / dj * math.cos(30 * j * DEG) for j, dj in d.items())]
    np.testing.assert_allclose(v, [expected], atol=1e-15)
    # repulsive: −Σ (gain/d) u_j
    v = avoid(obs(THREE), rays="sum", mode="repulsive")
    expected = [sum(-GAIN / dj * math.cos(30 * j * DEG) for j, dj in d.items()),
                sum(-GAIN / dj * math.sin(30 * j * DEG) for j, dj in d.items())]
    np.testing.assert_allclose(v, [expected], atol=1e-15)
    # with the falloff of each ray's own reading
    v = avoid(ranged(obs(THREE)), rays="sum", mode="repulsive", falloff="linear")
    expected = [sum(-4 * GAIN * (0.5 - dj) / 0.25 * math.cos(30 * j * DEG)
                    for j, dj in d.items()),
                sum(-4 * GAIN * (0.5 - dj) / 0.25 * math.sin(30 * j * DEG)
                    for j, dj in d.items())]
    np.testing.assert_allclose(v, [expected], atol=1e-15)


def test_sum_of_one_hit_is_the_closest_rule():
    o = obs(ring(r4=0.3))
    np.testing.assert_array_equal(avoid(o, rays="sum"), avoid(o))
    np.testing.assert_array_equal(avoid(obs(ring())), [[0.0, 0.0]])   # nothing seen


# --- behaviors.avoid_collision.side -----------------------------------------------------------


def test_obstacles_count_runs_of_hit_rays():
    # closest ray 0 at 0.2. Counter-clockwise: rays 1, 2, 3 (one wall: 3 rays, 1 obstacle);
    # clockwise: rays 8 and 10 (two posts: 2 rays, 2 obstacles). The goal is +y.
    readings = ring(r0=0.2, r1=0.3, r2=0.3, r3=0.3, r8=0.4, r10=0.4)
    by_rays = avoid(obs(readings))
    by_obstacles = avoid(obs(readings), side="obstacles")
    np.testing.assert_allclose(by_rays, [[0.0, -0.25]], atol=1e-15)       # fewer rays cw
    np.testing.assert_allclose(by_obstacles, [[0.0, 0.25]], atol=1e-15)   # fewer obstacles ccw


def test_a_run_across_ray_0_is_one_obstacle():
    # closest ray 3 (+y) at 0.1. Clockwise of it: rays 0 and 11, one run through the
    # wrap; counter-clockwise: rays 5 and 7, two runs. By rays a tie (2 and 2), so the
    # goal (−x) picks counter-clockwise (−x); by obstacles 1 < 2: clockwise (+x).
    readings = ring(r3=0.1, r0=0.3, r11=0.3, r5=0.3, r7=0.3)
    o = obs(readings, target=(-1.0, 0.0))
    np.testing.assert_allclose(avoid(o), [[-0.5, 0.0]], atol=1e-15)
    np.testing.assert_allclose(avoid(o, side="obstacles"), [[0.5, 0.0]], atol=1e-15)


def test_rays_wrap_for_a_full_circle_only():
    assert rays_wrap(Lidar(rays=12).ray_angles())
    assert not rays_wrap(Lidar(rays=12, angle_start=-math.pi / 2,
                               angle_end=math.pi / 2).ray_angles())


def test_the_side_rule_does_not_change_where_each_hit_is_its_own_obstacle():
    readings = ring(r0=0.2, r2=0.3, r4=0.3, r9=0.3)
    np.testing.assert_array_equal(avoid(obs(readings)), avoid(obs(readings), side="obstacles"))


# --- robots.clip ------------------------------------------------------------------------------


def _controller(clip: str, w2: float = 0.4) -> Controller:
    data = merge(BASE, {"robots": {"max_speed": 0.3, "clip": clip}})
    data["behaviors"] = {"avoid_collision": {"weight": 1.0, "gain": GAIN, "mode": "repulsive"},
                         "move_to_goal": {"weight": w2, "speed": 1.0}}
    return Controller(scenario_from_data(data))


@pytest.mark.parametrize(("clip", "command"), [
    # avoid: −(0.05 / 0.1) along +x = (−0.5, 0); goal: 0.4 · (0, 1) = (0, 0.4); top 0.3 m/s
    ("sum", [-0.5 * 0.3 / math.hypot(0.5, 0.4), 0.4 * 0.3 / math.hypot(0.5, 0.4)]),
    ("avoid_collision", [-0.3, 0.4]),
    ("move_to_goal", [-0.5, 0.3]),
])
def test_clip_bounds_the_named_term_only(clip, command):
    o = obs(ring(r0=0.1), leader=(0.0, 0.0), target=(0.0, 3.0))
    np.testing.assert_allclose(_controller(clip).command(o), [command], atol=1e-15)


def test_clip_below_the_top_speed_changes_nothing():
    # each term below 0.3 m/s, their sum (−0.125, 0.28) above it
    o = obs(ring(r0=0.4), leader=(0.0, 0.0), target=(0.0, 3.0))
    for clip in ("avoid_collision", "move_to_goal"):
        np.testing.assert_array_equal(_controller(clip, 0.28).command(o), [[-0.125, 0.28]])
    assert np.hypot(*_controller("sum", 0.28).command(o)[0]) == pytest.approx(0.3)


# --- leader.over ------------------------------------------------------------------------------

# robot 0 on the target (arrives in step 1), robot 1 failed at step 0 (stays where it is),
# robot 2 active, robot 3 vanished at step 0 (counts nowhere); nothing moves.
P = [(3.5, 1.0), (1.0, 0.5), (1.0, 1.5), (2.0, 1.0)]


def _leader_after(over: str, on_arrival: str = "remove", steps: int = 2):
    sim = Simulation(scenario(
        robots=explicit(*P), leader={"type": "virtual", "over": over},
        target={"center": [3.5, 1.0], "radius": 0.2, "on_arrival": on_arrival},
        faults=[{"kind": "fail", "robot": 1, "step": 0},
                {"kind": "vanish", "robot": 3, "step": 0}]))
    for _ in range(steps):
        sim.step()
    assert sim.arrival_step[0] == 1 and sim.status[1] == Status.FAILED
    return sim.leader_position


@pytest.mark.parametrize(("over", "members"), [
    ("active", [2]), ("unarrived", [1, 2]), ("all", [0, 1, 2])])
def test_leader_over(over, members):
    expected = np.mean([P[i] for i in members], axis=0)
    for on_arrival in ("remove", "stop"):   # removed: robot 0 counts at its arrival point
        np.testing.assert_allclose(_leader_after(over, on_arrival), expected, rtol=1e-15)


def test_leader_over_before_anything_happens_is_the_active_mean():
    # step 1's leader: robot 0 has not arrived yet; 1 failed, 3 vanished
    assert _leader_after("active", steps=1) is not None
    np.testing.assert_allclose(_leader_after("all", steps=1), np.mean(P[:3], axis=0))
    np.testing.assert_allclose(_leader_after("unarrived", steps=1), np.mean(P[:3], axis=0))
    np.testing.assert_allclose(_leader_after("active", steps=1), np.mean([P[0], P[2]], axis=0))


def test_unarrived_leaves_out_a_robot_that_arrived_and_goes_on():
    sim = Simulation(scenario(robots=explicit(P[0], P[2]),
                              leader={"type": "virtual", "over": "unarrived"},
                              target={"center": [3.5, 1.0], "radius": 0.2,
                                      "on_arrival": "continue"}))
    sim.step()
    sim.step()
    assert sim.status[0] == Status.ACTIVE and sim.arrival_step[0] == 1
    np.testing.assert_array_equal(sim.leader_position, P[2])


def test_leader_over_needs_everyone_to_hear_everyone():
    with pytest.raises(ScenarioError, match="leader.over"):
        scenario(leader={"type": "virtual", "over": "all"}, communication={"range": 1.0})


# --- collisions.on_crash ----------------------------------------------------------------------


def _crash_run(on_crash: str) -> Simulation:
    """One robot at 0.2 m/s along +x from x = 1 through a post at x = 1.51 (r 0.1): the
    contact begins in step 16 (x = 1.32, 0.19 m from the post's centre; 1.30 is 0.21)."""
    sim = Simulation(scenario(
        max_steps=150, physics={"contacts": "kinematic"},
        obstacles=[{"type": "circle", "center": [1.51, 1.0], "radius": 0.1}],
        behaviors={"move_to_goal": {"weight": 1.0, "speed": 0.2}},
        collisions={"crash_speed": 0.001, "on_crash": on_crash}), record_trajectory=True)
    return sim.run()


def test_on_crash_continue_counts_the_crash_and_the_robot_goes_on():
    stop, go = _crash_run("stop"), _crash_run("continue")
    assert stop.crashes == go.crashes == [{"step": 16, "robot": 0}]
    assert stop.status[0] == Status.CRASHED and stop.arrival_step[0] == -1
    assert go.status[0] == Status.ARRIVED
    # it went on through the post at 0.02 m a step to the target's edge at x = 3.3
    assert go.arrival_step[0] == math.ceil((3.3 - 1.0) / 0.02 - 1e-9)
    a, b = stop.trajectory.arrays()["positions"], go.trajectory.arrays()["positions"]
    assert a[:17].tobytes() == b[:17].tobytes()   # the same run up to the crash
    assert build_report(go)["robots"]["crashed"] == 0
    assert len(build_report(go)["crashes"]) == 1


def _report(sim) -> str:
    r = build_report(sim)
    for k in ("wall_time_s", "steps_per_second", "step_path"):   # the path is not a number
        r.pop(k, None)
    return json.dumps(r, sort_keys=True)


def test_on_crash_continue_on_the_small_step_is_the_general_steps():
    over = ["max_steps=300", "collisions.on_crash=continue", "behaviors.move_to_goal.weight=1"]
    runs = []
    for small_path in (True, False):
        sim = Simulation(load_scenario(builtin_path("paper/square9"), over),
                         record_trajectory=True, step="auto" if small_path else "general")
        assert (sim.small is not None) is small_path
        sim.run()
        runs.append((_report(sim), sim.trajectory.arrays()["positions"].tobytes(),
                     len(sim.crashes)))
    assert runs[0] == runs[1] and runs[0][2] > 0


# --- physics.detection ------------------------------------------------------------------------


def _fast_pass(detection: str) -> Simulation:
    """The clip off (max_speed 10): one robot at 5 m/s, 0.5 m a step, from x = 1 past a post
    at x = 1.25 (r 0.05): at every step's end it is 0.25 m from the post's centre (contact
    below 0.15), in between it runs through it."""
    sim = Simulation(scenario(
        max_steps=20, physics={"contacts": "kinematic", "detection": detection},
        robots={**explicit((1.0, 1.0)), "max_speed": 10.0},
        obstacles=[{"type": "circle", "center": [1.25, 1.0], "radius": 0.05}],
        behaviors={"move_to_goal": {"weight": 1.0, "speed": 5.0}}), record_trajectory=True)
    return sim.run()


def test_detection_once_a_step_misses_what_happens_between_two_steps():
    sub, once = _fast_pass("substeps"), _fast_pass("step")
    assert sub.max_substeps == math.ceil(2 * 5.0 * 0.1 / 0.1) and once.max_substeps == 1
    assert sub.collisions.counts()["robot_obstacle"]["events"] == 1
    assert once.collisions.counts()["robot_obstacle"]["events"] == 0
    # the motion itself is the same: p + V dt, arriving in step 5 (x = 3.5)
    assert sub.arrival_step[0] == once.arrival_step[0] == 5
    a, b = sub.trajectory.arrays()["positions"], once.trajectory.arrays()["positions"]
    assert a.tobytes() == b.tobytes()


def test_detection_once_a_step_is_todays_below_half_a_radius_a_substep():
    over = ["max_steps=300"]
    default = Simulation(load_scenario(builtin_path("paper/calibrated_kinematic"), over),
                         record_trajectory=True).run()
    once = Simulation(load_scenario(builtin_path("paper/calibrated_kinematic"),
                                    [*over, "physics.detection=step"]),
                      record_trajectory=True).run()
    assert default.max_substeps == 1
    ra, rb = json.loads(_report(default)), json.loads(_report(once))
    assert ra.pop("scenario_hash") != rb.pop("scenario_hash")
    assert ra == rb
    for key in ("positions", "status"):
        assert default.trajectory.arrays()[key].tobytes() == \
            once.trajectory.arrays()[key].tobytes()


def test_detection_step_needs_kinematic_contacts():
    with pytest.raises(ScenarioError, match="physics.detection"):
        scenario(physics={"detection": "step"})


# --- the defaults: data, hash, and the small step's refusals ----------------------------------

READINGS = [
    ("behaviors.avoid_collision.falloff", "inverse", "inverse_square"),
    ("behaviors.avoid_collision.rays", "closest", "sum"),
    ("behaviors.avoid_collision.side", "rays", "obstacles"),
    ("robots.clip", "sum", "avoid_collision"),
    ("leader.over", "active", "all"),
    ("collisions.on_crash", "stop", "continue"),
    ("physics.detection", "substeps", "step"),
]


@pytest.mark.parametrize(("key", "default", "other"), READINGS)
def test_a_default_reading_leaves_the_data_and_the_hash_as_they_were(key, default, other):
    base = ["physics.contacts=kinematic"] if key == "physics.detection" else []
    plain = load_scenario(builtin_path("paper/square9"), base)
    same = load_scenario(builtin_path("paper/square9"), [*base, f"{key}={default}"])
    changed = load_scenario(builtin_path("paper/square9"), [*base, f"{key}={other}"])
    assert same.to_data() == plain.to_data() and same.digest() == plain.digest()
    assert changed.digest() != plain.digest()
    # the data of a changed reading loads back to the same scenario
    assert scenario_from_data(changed.to_data()).digest() == changed.digest()


def test_a_group_behaviors_default_reading_is_left_out_too():
    groups = [{"count": 1, "formation": {"type": "explicit", "positions": [[1.0, 1.0]]},
               "behaviors": {"avoid_collision": {"weight": 1.0}}},
              {"count": 1, "formation": {"type": "explicit", "positions": [[2.0, 1.0]]}}]
    data = scenario(robots=groups).to_data()
    assert "falloff" not in json.dumps(data)


def test_the_small_step_refuses_the_leader_reading():
    # the avoidance readings and robots.clip it models (tests/core/test_small.py)
    sim = Simulation(scenario(leader={"type": "virtual", "over": "unarrived"}))
    assert sim.small is None and "leader.over" in small.refusal(sim)


@pytest.mark.parametrize("override", [
    "behaviors.avoid_collision.falloff=linear", "behaviors.avoid_collision.rays=sum",
    "behaviors.avoid_collision.side=obstacles", "robots.clip=avoid_collision",
    "leader.over=unarrived"])
def test_a_reading_on_the_general_path_matches_the_small_steps_refusal(override):
    """A reading gives the same numbers on the small step (which models it or refuses
    it) and on the general one."""
    runs = []
    for path in ("auto", "general"):
        sim = Simulation(load_scenario("square9", [override, "max_steps=150"]),
                         record_trajectory=True, step=path).run()
        runs.append((_report(sim), sim.trajectory.arrays()["positions"].tobytes()))
    assert runs[0] == runs[1]
