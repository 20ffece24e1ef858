"""The physical world (SPEC §1.4–1.5): force-limited actuation, contacts that push back,
substeps against tunnelling, and robots that become obstacles.

How build_world lays out a swarm: its creation order is a speed detail that must not
change a single number the physics computes.

World's cached batch state always equals what the pymunk bodies hold."""

import math

import numpy as np
import pymunk
import pytest
from scenario_helpers import explicit, scenario, simulation

from swarmphys import Status
from swarmphys.core.physics.world import (
    COLLISION_SLOP_FRACTION,
    ROBOT,
    World,
    build_world,
    static_space,
)
from swarmphys.core.swarm.end_rules import Stall
from swarmphys.core.swarm.formation import formation_positions
from swarmphys.errors import ScenarioError
from swarmphys.sensing.lidar import robot_filter
from swarmphys.spec.seeding import generator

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

    from swarmphys.core.physics.world import build_world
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
    from swarmphys.core.physics.world import Entity

    assert w.entity_of[w.shapes[3]] == Entity("robot", 3)
    _drive(w)
    assert w.positions()[3, 0] > 1.0
    w.remove(1)
    starts = np.array([[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [1.0, 1.6]])
    w.reset(starts)
    assert w.positions().tolist() == starts.tolist() and w.in_world.all()
    assert not w.velocities().any()


# 49 robots 1 mm apart with walls and an obstacle: contacts from the first substep
CROWD = dict(
    arena={"size": [3.0, 3.0], "walls": True},
    robots={"count": 49, "formation": {"type": "grid", "center": [1.0, 1.5], "spacing": 0.201},
            "radius": 0.1, "max_force": 10.0, "friction": 0.7, "elasticity": 0.3},
    obstacles=[{"type": "circle", "center": [2.2, 1.5], "radius": 0.3}],
)


def interleaved_world(sc, **extra) -> World:
    """The plain construction: robot after robot, body, shape, control body and joint
    created and added together (``extra``: more arguments of the constructor)."""
    space = static_space(sc)  # the border, then the obstacles, as build_world adds them
    space.gravity = (0.0, 0.0)
    space.damping = sc.physics.damping
    space.iterations = sc.physics.iterations
    space.collision_slop = COLLISION_SLOP_FRACTION * sc.robots.radius
    for s in space.shapes:  # the border has these already; the obstacles take them here
        s.friction, s.elasticity = sc.robots.friction, sc.robots.elasticity
    rb = sc.robots
    moment = pymunk.moment_for_circle(rb.mass, 0, rb.radius)
    bodies, shapes, controls, joints = [], [], [], []
    for i, (x, y) in enumerate(formation_positions(rb, generator(sc.seed, "formation"))):
        body = pymunk.Body(rb.mass, moment)
        body.position = (float(x), float(y))
        shape = pymunk.Circle(body, rb.radius)
        shape.friction, shape.elasticity = rb.friction, rb.elasticity
        shape.collision_type = ROBOT
        shape.filter = robot_filter(i)
        control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        control.position = body.position
        joint = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
        joint.max_bias = 0.0
        joint.max_force = rb.max_force
        space.add(body, shape, control, joint)
        bodies.append(body)
        shapes.append(shape)
        controls.append(control)
        joints.append(joint)
    return World(space=space, robots=rb, bodies=bodies, shapes=shapes,
                 controls=controls, joints=joints, entity_of={}, **extra)


def touching(world) -> set:
    """The pairs of shapes in contact, through the robots' bodies."""
    pairs = set()
    for body in world.bodies:
        body.each_arbiter(lambda arb: pairs.add(frozenset(arb.shapes)))
    return pairs


def test_world_steps_bit_for_bit_like_the_interleaved_construction():
    sc = scenario(**CROWD)
    fast = build_world(sc, generator(sc.seed, "formation"))
    plain = interleaved_world(sc)
    np.testing.assert_array_equal(fast.positions(), plain.positions())
    rng = np.random.default_rng(1)
    idx = np.arange(fast.count)
    contacts = 0
    for _ in range(40):
        # everyone pushes into the crowd's centre and the obstacle, with a random kick
        pos = fast.positions()
        toward = np.array([1.6, 1.5]) - pos
        command = toward / np.hypot(*toward.T)[:, None] + rng.uniform(-0.5, 0.5, pos.shape)
        for w in (fast, plain):
            w.set_targets(idx, command)
            w.step(0.1 / 20, 20)
        contacts = max(contacts, len(touching(fast)))
        np.testing.assert_array_equal(fast.positions(), plain.positions())
        np.testing.assert_array_equal(fast.velocities(), plain.velocities())
    assert contacts > 49   # the crowd was packed: the solver order mattered


def test_a_world_is_whole_when_constructed():
    """What build_world gives a world (its arena, control period, obstacles) goes through
    the constructor: a world made by hand with an arena refuses a point outside it, one
    made without takes any finite point."""
    from swarmphys.errors import ArgumentError

    sc = scenario(**CROWD)
    w = build_world(sc, generator(sc.seed, "formation"))
    assert (w.arena, w.control_dt, w.placed, w.movers, w.pushed) == \
        (tuple(sc.arena.size), sc.dt, {}, [], [])
    bare = interleaved_world(sc)
    assert (bare.arena, bare.control_dt) == (None, 0.0)
    bare.teleport(0, (50.0, 50.0))
    walled = interleaved_world(sc, arena=(3.0, 3.0), control_dt=0.1, placed={2: []})
    assert (walled.control_dt, walled.placed) == (0.1, {2: []})
    with pytest.raises(ArgumentError, match=r"\(50, 50\): .* inside the 3 × 3 m arena"):
        walled.teleport(0, (50.0, 50.0))


def test_robots_join_the_space_in_id_order():
    sc = scenario(**CROWD)
    w = build_world(sc, generator(sc.seed, "formation"))
    assert list(w.space.constraints) == w.joints
    robot_shapes = [s for s in list(w.space.shapes) if s.collision_type == ROBOT]
    assert robot_shapes == w.shapes
    assert [w.joints[i].b for i in range(w.count)] == w.bodies
    assert all(j.a is c for j, c in zip(w.joints, w.controls))


def body_state(sim):
    w = sim.world
    pos = np.array([tuple(b.position) if w.in_world[i] else (np.nan, np.nan)
                    for i, b in enumerate(w.bodies)])
    vel = np.array([tuple(b.velocity) if w.in_world[i] and w.joints[i] is not None
                    else (0.0, 0.0) for i, b in enumerate(w.bodies)])
    return pos, vel


def test_cached_state_follows_steps_stops_and_removals():
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.5), (2.0, 1.0), (3.3, 1.0)),
                     behaviors={"move_to_goal": {"weight": 1.0}},
                     faults=[{"step": 3, "robot": 1, "kind": "fail"}],
                     target={"center": [3.5, 1.0], "radius": 0.3, "on_arrival": "remove"})
    for _ in range(8):
        sim.step()
        pos, vel = body_state(sim)
        np.testing.assert_array_equal(sim.world.positions(), pos)
        np.testing.assert_array_equal(sim.world.velocities(), vel)
    assert sim.status[1] == Status.FAILED and sim.status[3] == Status.ARRIVED
    assert np.isnan(sim.world.positions()[3]).all()
    assert np.isfinite(sim.world.positions()[1]).all()


def test_stall_history_is_kept_only_when_a_stall_can_end_the_run():
    short = simulation(max_steps=20, stall={"steps": 20, "distance": 0.01})
    assert not any(isinstance(r, Stall) for r in short.end_rules.rules)
    short.run()
    assert short.end_reason == "max_steps" and short.steps == 20
    long = simulation(max_steps=40, stall={"steps": 10, "distance": 0.01})
    long.run()
    assert long.end_reason == "stall" and long.steps == 10    # a lone robot that never moves


# --- the life cycle refuses values before they reach pymunk (issue 23) ------------
# Chipmunk aborts the process on a negative or NaN force limit ("maxForce must be
# positive", exit 134), and a Simulation's arrays have one entry per starting robot.

def _walled():
    """square9 inside solid walls (8 × 6 m): a position outside is refused too."""
    from swarmphys import Simulation, load_scenario

    return Simulation(load_scenario("square9", ["arena.walls=true", "max_steps=30"]))


BAD_INDEX = [9, 99, -1, -9, 1.5, True, "0", None, np.array([0, 1])]
BAD_POINT = [(np.nan, 1.0), (1.0, np.inf), (-np.inf, 1.0), (-0.5, 1.0), (1.0, -2.0),
             (9.0, 1.0), (1.0,), (1.0, 2.0, 3.0), [[1.0, 2.0]], "ab", None, (1 + 2j, 1.0),
             (True, False)]
BAD_FORCE = [np.nan, np.inf, -np.inf, -1.0, -1e-300, [1.0, 2.0], np.array([3.0]), "5",
             None, True, 1 + 0j]
LIFE_CYCLE = {
    "stop_actuating": lambda sim, i: sim.world.stop_actuating(i),
    "set_max_force": lambda sim, i: sim.world.set_max_force(i, 5.0),
    "teleport": lambda sim, i: sim.world.teleport(i, (1.0, 1.0)),
    "respawn": lambda sim, i: sim.world.respawn(i, (1.0, 1.0)),
    "revive": lambda sim, i: sim.revive(i, (1.0, 1.0)),
}


def _unchanged(sim, before) -> None:
    """Nothing moved, and the run still steps to the same end as an untouched one."""
    assert sim.world.positions().tobytes() == before
    assert sim.world.count == 9 and sim.world.in_world.all()
    sim.run()
    assert sim.steps == 30 and sim.end_reason == "max_steps"


@pytest.mark.parametrize("method", sorted(LIFE_CYCLE))
@pytest.mark.parametrize("i", BAD_INDEX, ids=repr)
def test_a_wrong_robot_index_is_refused(method, i):
    from swarmphys.errors import ArgumentError

    sim = _walled()
    before = sim.world.positions().tobytes()
    with pytest.raises(ArgumentError, match="robot index"):
        LIFE_CYCLE[method](sim, i)
    _unchanged(sim, before)


@pytest.mark.parametrize("method", ["teleport", "respawn", "revive"])
@pytest.mark.parametrize("p", BAD_POINT, ids=repr)
def test_a_position_that_is_not_a_finite_point_in_the_arena_is_refused(method, p):
    from swarmphys.errors import ArgumentError

    sim = _walled()
    before = sim.world.positions().tobytes()
    call = {"teleport": sim.world.teleport, "respawn": sim.world.respawn,
            "revive": sim.revive}[method]
    with pytest.raises(ArgumentError, match="position"):
        call(0, p)
    _unchanged(sim, before)


@pytest.mark.parametrize("force", BAD_FORCE, ids=repr)
@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
def test_a_force_limit_that_is_not_finite_and_non_negative_is_refused(force, contacts):
    from swarmphys import Simulation, load_scenario
    from swarmphys.errors import ArgumentError

    sim = Simulation(load_scenario("square9", [f"physics.contacts={contacts}",
                                               "max_steps=30"]))
    before = sim.world.positions().tobytes()
    with pytest.raises(ArgumentError, match="force"):
        sim.world.set_max_force(3, force)
    if contacts == "rigid":
        assert sim.world.joints[3].max_force == sim.scenario.robots.max_force
    _unchanged(sim, before)


def test_a_zero_or_finite_force_limit_and_numpy_numbers_are_taken():
    sim = _walled()
    sim.world.set_max_force(np.int64(2), np.float32(0.0))
    sim.world.set_max_force(4, 3)
    assert sim.world.joints[2].max_force == 0.0 and sim.world.joints[4].max_force == 3.0
    sim.world.teleport(np.int32(1), np.array([4.0, 3.0]))
    assert sim.world.positions()[1].tolist() == [4.0, 3.0]


@pytest.mark.parametrize("positions", [np.zeros((3, 2)), np.zeros((9, 3)), np.zeros(18),
                                       np.full((9, 2), np.nan), [[1, 1]] * 8 + [[1, -1]],
                                       "positions", None], ids=repr)
def test_world_reset_refuses_a_wrong_shape_or_bad_rows(positions):
    from swarmphys.errors import ArgumentError

    sim = _walled()
    before = sim.world.positions().tobytes()
    with pytest.raises(ArgumentError, match="positions"):
        sim.world.reset(positions)
    _unchanged(sim, before)


def test_a_simulations_world_refuses_add_and_remove():
    """``World.add`` on a running Simulation wrote past its 9-entry arrays (a heap
    corruption, SIGABRT); ``remove`` would leave an ACTIVE robot out of the world."""
    from swarmphys.errors import UsageError

    sim = _walled()
    sim.step()
    before = sim.world.positions().tobytes()
    with pytest.raises(UsageError, match=r"World\.add: .*Simulation.*9 robots"):
        sim.world.add((1.0, 1.0))
    for i in (0, 8, -1, 99):
        with pytest.raises(UsageError, match=r"World\.remove"):
            sim.world.remove(i)
    assert sim.world.positions().tobytes() == before
    sim.run()
    assert sim.steps == 30
    sim.reset()                        # a new world: still the Simulation's
    with pytest.raises(UsageError):
        sim.world.add((1.0, 1.0))


def test_a_world_of_ones_own_refuses_wrong_indices_and_negative_ones_in_remove():
    """``remove(-1)`` took out robot 8 (Python's negative indexing); ``remove(99)`` was a
    bare IndexError."""
    from swarmphys.errors import ArgumentError

    w = build_world(scenario(robots=explicit((1, 1), (2, 1), (3, 1), radius=R)),
                    generator(1, "formation"))
    for i in (-1, 3, 99):
        with pytest.raises(ArgumentError, match=f"robot index {i}: the world has robots 0 to 2"):
            w.remove(i)
    assert w.in_world.all()
    with pytest.raises(ArgumentError, match="position"):
        w.add((np.nan, 0.0))
    assert w.count == 3
    w.remove(2)
    assert w.in_world.tolist() == [True, True, False]


def _heap_in_use() -> int | None:
    """Bytes glibc's malloc has handed out and not had back (``mallinfo2``), after a
    collection: native allocations that RSS shows only blurred by fragmentation."""
    import ctypes
    import gc

    class MallInfo2(ctypes.Structure):
        _fields_ = [(n, ctypes.c_size_t) for n in (
            "arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks",
            "uordblks", "fordblks", "keepcost")]

    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallinfo2.restype = MallInfo2
    except (OSError, AttributeError):
        return None
    gc.collect()
    info = libc.mallinfo2()
    return info.uordblks + info.hblkhd


@pytest.mark.slow
@pytest.mark.parametrize("name", ["square9", "paper/square9_kinematic"])
def test_a_reset_frees_the_worlds_native_memory(name):
    """pymunk.batch.Buffer never frees its C arrays: each reset leaked ~1.8 KB (1.4 KB
    kinematic), 24.6 MiB of RSS over 3,000 resets of square9. Through batch_buffer the
    heap in use stays within 300 B a reset (what is left is Python's own noise)."""
    from swarmphys import Simulation, load_scenario

    if _heap_in_use() is None:
        pytest.skip("needs glibc's mallinfo2")
    sim = Simulation(load_scenario(name))
    for _ in range(50):
        sim.reset()
        sim.step()
    before = _heap_in_use()
    for _ in range(500):
        sim.reset()
        sim.step()
    assert (_heap_in_use() - before) / 500 < 300
