"""The physical world (SPEC §1.4–1.5): force-limited actuation, contacts that push back,
substeps against tunnelling, and robots that become obstacles."""

import math

import numpy as np
import pytest
from scenario_helpers import explicit, simulation

from swarmphys import Status
from swarmphys.errors import ScenarioError

R = 0.1

# two robots pulled together: keep_distance toward their virtual leader (the midpoint)
# with a reference distance of ~0 and a gain high enough to saturate max_speed
PULL = {"keep_distance": {"weight": 1.0, "gain": 100.0, "distance": 0.001}}


RULES = ["speed", "closing"]
"""physics.substep_rule: every impact test runs under both."""


def head_on(x1=2.0, steps=30, physics=None, rule="speed", **robots):
    sim = simulation(robots=explicit((1.0, 1.0), (x1, 1.0), **robots), behaviors=PULL,
                     max_steps=steps, physics={"substep_rule": rule, **(physics or {})})
    gaps = []
    while sim.step():
        p = sim.positions
        gaps.append(math.hypot(*(p[1] - p[0])) - 2 * R)
    return sim, np.array(gaps)


# the impact can fall anywhere within a substep: try several phases
@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("x1", np.linspace(2.0, 2.05, 6))
def test_robots_driven_head_on_overlap_less_than_a_tenth_of_a_radius(x1, rule):
    sim, gaps = head_on(x1, rule=rule)
    assert sim.collisions.counts()["robot_robot"]["episodes"] == 1
    assert gaps.min() > -0.1 * R
    assert sim.metrics.min_separation > -0.1 * R
    # and they do meet: pushing against each other, they stay in contact
    assert gaps[-1] < 0.01 * R


@pytest.mark.parametrize("robots", [{"max_force": 100.0, "max_speed": 2.0},
                                    {"max_speed": 0.3}, {"max_speed": 0.1},
                                    {"max_force": 1000.0}])
@pytest.mark.parametrize("rule", RULES)
def test_other_speeds_and_actuators_do_not_overlap(robots, rule):
    sim, gaps = head_on(steps=60, rule=rule, **robots)
    assert sim.collisions.counts()["robot_robot"]["events"] >= 1
    assert gaps.min() > -0.1 * R


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("bound", [0.3, 1.0])
def test_a_looser_overlap_bound_lets_head_on_robots_overlap_up_to_it(bound, rule):
    worst = 0.0
    for x1 in np.linspace(2.0, 2.05, 6):
        sim, gaps = head_on(x1, physics={"max_overlap": bound, "substeps": 1}, rule=rule)
        assert gaps.min() > -bound * R
        assert sim.max_substeps == math.ceil(2 * 1.0 * 0.1 / (bound * R))   # 2 m/s closing
        worst = min(worst, gaps.min())
    assert worst < -0.1 * R      # beyond the default's bound: the key takes effect


def test_actuator_force_is_bounded():
    # from rest, max_force 1 N on 1 kg gives at most 1 m/s² (damping only slows it):
    # after one step of 0.1 s the robot moved at most a t² / 2 = 5 mm
    sim = simulation(robots=explicit((1.0, 1.0), max_force=1.0, max_speed=1.0),
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
                     target={"center": [3.5, 1.0]})
    sim.step()
    assert 0 < sim.positions[0, 0] - 1.0 <= 0.5 * 1.0 * 0.1**2 + 1e-12
    assert sim.world.velocities()[0, 0] <= 0.1 + 1e-12


def test_robot_reaches_commanded_speed():
    sim = simulation(robots=explicit((1.0, 1.0), max_speed=0.5),
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 0.5}},
                     target={"center": [3.5, 1.0]})
    for _ in range(5):
        sim.step()
    assert sim.world.velocities()[0] == pytest.approx([0.5, 0.0], abs=0.01)


@pytest.mark.parametrize("rule", RULES)
@pytest.mark.parametrize("max_speed", [1.0, 5.0, 20.0])
def test_robot_driven_into_a_thin_wall_never_passes(max_speed, rule):
    # a 2 cm wall at x = 0.5 (faces at 0.49 and 0.51), the target behind it
    sim = simulation(robots=explicit((1.0, 1.0), max_speed=max_speed),
                     physics={"substep_rule": rule},
                     obstacles=[{"type": "wall", "points": [[0.5, 0.0], [0.5, 2.0]],
                                 "thickness": 0.02}],
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": max_speed}},
                     target={"center": [-3.0, 1.0], "radius": 0.1}, max_steps=40)
    xs = [sim.positions[0, 0]]
    while sim.step():
        xs.append(sim.positions[0, 0])
        # substeps follow the speed: never more than half a radius of motion per substep
        assert abs(xs[-1] - xs[-2]) / sim.substeps <= 0.5 * R
    xs = np.array(xs)
    assert xs.min() > 0.51 + R - 0.1 * R
    assert xs[-1] == pytest.approx(0.51 + R, abs=0.02 * R)   # pressed against the wall
    counts = sim.collisions.counts()["robot_wall"]
    assert counts["episodes"] == 1
    # at 20 m/s the robot bounces off (elasticity 0.2) and hits again: same episode
    assert counts["events"] == 1 if max_speed <= 5 else counts["events"] >= 1
    ev = sim.collisions.events[0]
    assert (ev.category, ev.robot, ev.other) == ("robot_wall", 0, "wall:0")
    assert ev.x == pytest.approx(0.51, abs=0.1 * R)


@pytest.mark.parametrize("rule", RULES)
def test_robot_driven_into_arena_border_stays_inside(rule):
    sim = simulation(robots=explicit((0.5, 1.0), max_speed=5.0), physics={"substep_rule": rule},
                     arena={"size": [4.0, 2.0], "walls": True},
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 5.0}},
                     target={"center": [-3.0, 1.0], "radius": 0.1}, max_steps=20)
    while sim.step():
        assert sim.positions[0, 0] > R - 0.1 * R
    ev = sim.collisions.events
    assert [(e.category, e.other) for e in ev] == [("robot_wall", "wall:arena")]


@pytest.mark.parametrize("rule", RULES)
def test_stopped_robot_is_an_immovable_obstacle(rule):
    # robot 1 fails at once and becomes static; robot 0 is driven into it
    sim = simulation(robots=explicit((1.0, 1.0), (1.5, 1.0)), physics={"substep_rule": rule},
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
                     target={"center": [3.5, 1.0]},
                     faults=[{"step": 0, "robot": 1, "kind": "fail"}], max_steps=20)
    sim.run()
    assert sim.status[1] == Status.FAILED
    assert tuple(sim.positions[1]) == (1.5, 1.0)
    assert sim.positions[0, 0] == pytest.approx(1.5 - 2 * R, abs=0.02 * R)
    assert sim.collisions.counts()["robot_robot"]["episodes"] == 1


def test_robots_overlapping_an_obstacle_at_start_are_refused():
    with pytest.raises(ScenarioError, match="robot 0 .* overlaps an obstacle"):
        simulation(robots=explicit((1.0, 1.0)),
                   obstacles=[{"type": "circle", "center": [1.15, 1.0], "radius": 0.1}])


def test_box_obstacle_is_rotated_about_its_centre():
    # a 0.4 × 0.1 box at (1.5, 1) rotated 90° is 0.1 wide along x: face at x = 1.45
    from swarmphys.sensing.lidar import SegmentQueryLidar

    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.3)),
                     obstacles=[{"type": "box", "center": [1.5, 1.0], "size": [0.4, 0.1],
                                 "angle": math.pi / 2}])
    lidar = SegmentQueryLidar(sim.scenario.robots.lidar, R)
    r = lidar.scan(sim.world, np.array([0, 1]), sim.positions)
    assert r[0, 0] == pytest.approx(1.45 - 1.0 - R, abs=1e-9)
    assert np.isinf(r[1, 0])        # y = 1.3 passes above the box (top at y = 1.2)


def test_commands_reach_the_right_robots_after_others_stop_or_leave():
    # four robots pulled toward their midpoint, each along its own direction; robot 1 fails
    # at once and robot 3 is removed at the target in step 1: the batch rows of the others
    # move, and each must still get its own command
    pos = [(1.0, 1.0), (2.0, 1.0), (1.5, 1.6), (2.6, 1.6)]
    sim = simulation(robots=explicit(*pos, max_speed=0.3),
                     behaviors={"keep_distance": {"weight": 1.0, "gain": 1.0,
                                                  "distance": 0.01}},
                     target={"center": [2.6, 1.6], "radius": 0.05},
                     faults=[{"step": 0, "robot": 1, "kind": "fail"}])
    sim.step()
    assert list(sim.status) == [Status.ACTIVE, Status.FAILED, Status.ACTIVE, Status.ARRIVED]
    for _ in range(6):
        sim.step()
    v = sim.world.velocities()
    for i in (0, 2):
        assert v[i] == pytest.approx(sim.command[i], abs=0.02), i
    # the leader is the mean of robots 0 and 2; each moves toward it
    lead = sim.leader_position
    for i in (0, 2):
        to_leader = lead - sim.positions[i]
        assert v[i] @ to_leader > 0.9 * np.hypot(*v[i]) * np.hypot(*to_leader)
    assert tuple(sim.positions[1]) == (2.0, 1.0)
    assert np.isnan(sim.positions[3]).all()


# --- the life-cycle API -------------------------------------------------------------


def _lifecycle_world():
    from scenario_helpers import scenario

    from swarmphys.core.world import build_world
    from swarmphys.spec.seeding import generator

    sc = scenario(robots=explicit((1.0, 1.0), (2.0, 1.0), (3.0, 1.0)))
    return build_world(sc, generator(sc.seed, "formation"))


def _drive(w, steps: int = 10):
    idx = np.flatnonzero([j is not None for j in w.joints])
    for _ in range(steps):
        w.set_targets(idx, np.tile([0.5, 0.0], (len(idx), 1)))
        w.step(0.025, 4)


def test_respawn_brings_back_a_removed_or_static_robot_that_drives_again():
    w = _lifecycle_world()
    w.remove(0)
    w.stop_actuating(1)
    assert np.isnan(w.positions()[0]).all() and w.velocities()[1].tolist() == [0.0, 0.0]
    _drive(w)
    assert w.positions()[1].tolist() == [2.0, 1.0]         # static: did not move
    w.respawn(0, (0.5, 0.5))
    w.respawn(1, (2.0, 1.5))
    assert w.in_world.all() and w.positions()[0].tolist() == [0.5, 0.5]
    assert w.bodies[1].mass == w.robots.mass and w.joints[1].max_force == w.max_force
    _drive(w)
    p = w.positions()
    assert p[0, 0] > 0.5 and p[1, 0] > 2.0 and w.velocities()[0, 0] > 0.1


def test_teleport_moves_a_robot_at_rest_and_positions_follow_without_invalidate():
    w = _lifecycle_world()
    _drive(w, 5)
    w.teleport(2, (3.5, 1.5))
    assert w.positions()[2].tolist() == [3.5, 1.5] and w.velocities()[2].tolist() == [0, 0]
    w.stop_actuating(1)
    w.teleport(1, (2.0, 0.5))
    assert w.positions()[1].tolist() == [2.0, 0.5]
    _drive(w, 1)
    assert w.positions()[1].tolist() == [2.0, 0.5]           # still a static obstacle


def test_add_gives_a_new_actuated_robot_and_reset_puts_everyone_back():
    w = _lifecycle_world()
    i = w.add((1.0, 1.6))
    assert i == 3 and w.count == 4 and w.positions()[3].tolist() == [1.0, 1.6]
    from swarmphys.core.world import Entity

    assert w.entity_of[w.shapes[3]] == Entity("robot", 3)
    _drive(w)
    assert w.positions()[3, 0] > 1.0
    w.remove(1)
    starts = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [1.0, 1.6]])
    w.reset(starts)
    assert w.positions().tolist() == starts.tolist() and w.in_world.all()
    assert not w.velocities().any()
