"""How build_world lays out a swarm: its creation order is a speed detail that must not
change a single number the physics computes."""

import numpy as np
import pymunk
from scenario_helpers import scenario

from swarmphys.core.formation import formation_positions
from swarmphys.core.world import (
    COLLISION_SLOP_FRACTION,
    ROBOT,
    World,
    _border,
    _obstacle,
    build_world,
)
from swarmphys.sensing.lidar import robot_filter
from swarmphys.spec.seeding import generator

# 49 robots 1 mm apart with walls and an obstacle: contacts from the first substep
CROWD = dict(
    arena={"size": [3.0, 3.0], "walls": True},
    robots={"count": 49, "formation": {"type": "grid", "center": [1.0, 1.5], "spacing": 0.201},
            "radius": 0.1, "max_force": 10.0, "friction": 0.7, "elasticity": 0.3},
    obstacles=[{"type": "circle", "center": [2.2, 1.5], "radius": 0.3}],
)


def interleaved_world(sc) -> World:
    """The plain construction: robot after robot, body, shape, control body and joint
    created and added together."""
    space = pymunk.Space(threaded=False)
    space.gravity = (0.0, 0.0)
    space.damping = sc.physics.damping
    space.iterations = sc.physics.iterations
    space.collision_slop = COLLISION_SLOP_FRACTION * sc.robots.radius
    _border(space, sc)
    for ob in sc.obstacles:
        shapes = _obstacle(space.static_body, ob)
        for s in shapes:
            s.friction, s.elasticity = sc.robots.friction, sc.robots.elasticity
        space.add(*shapes)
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
                 controls=controls, joints=joints, entity_of={})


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


def test_robots_join_the_space_in_id_order():
    sc = scenario(**CROWD)
    w = build_world(sc, generator(sc.seed, "formation"))
    assert list(w.space.constraints) == w.joints
    robot_shapes = [s for s in list(w.space.shapes) if s.collision_type == ROBOT]
    assert robot_shapes == w.shapes
    assert [w.joints[i].b for i in range(w.count)] == w.bodies
    assert all(j.a is c for j, c in zip(w.joints, w.controls))
