"""Building the physical world from a scenario: :func:`build_world` (space, arena,
obstacles, robots), and the start checks a sweep makes without building one
(:func:`check_start`, :func:`static_space`, :func:`random_layout`).

The world it builds is a :class:`~swarmphys.core.physics.bodies.World` (rigid contacts) or a
:class:`~swarmphys.core.physics.contacts.KinematicWorld`, complete when it is constructed.
The world's own names (``World``, ``Entity``, the collision types, ``batch_buffer``,
``torque_limit``) live in :mod:`swarmphys.core.physics.bodies` and are importable from here
too, the path the docs give.
"""

from __future__ import annotations

import numpy as np
import pymunk

from ...errors import ScenarioError
from ...spec.scenario import (
    COLLISION_SLOP_FRACTION,
    BoxObstacle,
    CircleObstacle,
    PolygonObstacle,
    RandomObstacles,
    Robots,
    Scenario,
    WallObstacle,
    box_corners,
)
from ...spec.seeding import generator
from ..swarm.formation import check_separation, formation_positions
from ..swarm.groups import Groups
from .bodies import (
    ARENA,
    MAP,
    OBSTACLE,
    ROBOT,
    WALL,
    Entity,
    World,
    _actuator,
    _gear,
    _robot_shape,
    batch_buffer,
    torque_limit,
)
from .contacts import KinematicWorld, free_bodies
from .drive import DriveParams
from .obstacles import Mover, Pushed
from .placement import has_random, place

__all__ = ["ARENA", "BORDER_THICKNESS", "MAP", "OBSTACLE", "ROBOT", "WALL", "Entity", "World",
           "batch_buffer", "build_world", "check_start", "random_layout", "start_positions",
           "static_space", "torque_limit"]

BORDER_THICKNESS = 0.5
"""Arena border walls are this thick (m), outside the arena, so nothing tunnels through."""


def build_world(scenario: Scenario, rng: np.random.Generator,
                obstacle_rng: np.random.Generator | None = None) -> World:
    """Create the space, arena, obstacles and robots of ``scenario``.

    rng: the formation generator; obstacle_rng: the one random obstacles are placed
    from (default the scenario seed's ``obstacles`` stream).

    Raises :class:`ScenarioError` when robots overlap each other, an obstacle
    or the arena border at the start, or random obstacles find no room.
    """
    space = pymunk.Space(threaded=False)
    space.gravity = (0.0, 0.0)
    space.damping = scenario.physics.damping
    space.iterations = scenario.physics.iterations
    # pymunk's default slop (0.1) is meant for pixels; in metres it would let
    # robots sink 10 cm into each other
    space.collision_slop = COLLISION_SLOP_FRACTION * min(g.radius for g in scenario.groups)
    entity_of: dict[pymunk.Shape, Entity] = {}
    first = scenario.groups[0]

    walls = _border(space, scenario) if scenario.arena.walls else []
    for s in walls:
        entity_of[s] = Entity("wall", ARENA)
    drawn = _map_walls(space, scenario)
    for s in drawn:
        entity_of[s] = Entity("wall", MAP)
    walls += drawn
    obstacle_shapes: list[list[pymunk.Shape]] = []
    movers, pushed = [], []
    for k, ob in enumerate(scenario.obstacles):
        if isinstance(ob, RandomObstacles):
            obstacle_shapes.append([])   # placed once the robots' starts are known
            continue
        if not getattr(ob, "fixed", True):
            mobile = _mobile(space, ob)
            for s in mobile.shapes:
                _surface(s, scenario, OBSTACLE)
                entity_of[s] = Entity("obstacle", k)
            (movers if ob.motion is not None else pushed).append((k, mobile))
            obstacle_shapes.append(list(mobile.shapes))
            continue
        shapes = _obstacle(space.static_body, ob)
        kind = "wall" if isinstance(ob, WallObstacle) else "obstacle"
        for s in shapes:
            _surface(s, scenario, WALL if kind == "wall" else OBSTACLE)
            entity_of[s] = Entity(kind, k)
        space.add(*shapes)
        obstacle_shapes.append(shapes)

    groups = Groups.of_scenario(scenario)
    pos = start_positions(scenario, rng)
    _check_start(space, scenario, pos)
    placed = _place_random(space, scenario, pos, obstacle_rng)
    for k, pairs in placed.items():
        for j, (_, s) in enumerate(pairs):
            _surface(s, scenario, OBSTACLE)
            entity_of[s] = Entity("obstacle", k, j)
        obstacle_shapes[k] = [s for _, s in pairs]
    kinematic = scenario.physics.contacts == "kinematic"
    bodies, controls, joints = [], [], []
    gears = []
    for k, rb in enumerate(scenario.groups):
        part = pos[groups.start[k]:groups.start[k + 1]]
        if kinematic:
            b, c, j = free_bodies(rb, part)
            g = [None] * len(b)
        else:
            b, c, j, g = _actuated_bodies(rb, part)
        if rb.formation.heading != 0.0:  # 0: pymunk's own start, the same bits as before
            for body in b:
                body.angle = rb.formation.heading
        bodies += b
        controls += c
        joints += j
        gears += g
    shapes = [_robot_shape(body, groups.spec(i), i) for i, body in enumerate(bodies)]
    for i, (body, shape, control, joint, gear) in enumerate(
            zip(bodies, shapes, controls, joints, gears)):
        if control is None:
            space.add(body, shape)
        elif gear is None:
            space.add(body, shape, control, joint)
        else:
            space.add(body, shape, control, joint, gear)
        entity_of[shape] = Entity("robot", i)
    parts = dict(space=space, robots=first, bodies=bodies, shapes=shapes, controls=controls,
                 joints=joints, entity_of=entity_of, obstacle_shapes=obstacle_shapes,
                 wall_shapes=walls, groups=groups, gears=gears,
                 placed={k: [ob for ob, _ in pairs] for k, pairs in placed.items()},
                 movers=movers, pushed=pushed, control_dt=scenario.dt,
                 arena=tuple(float(v) for v in scenario.arena.size)
                 if scenario.arena.walls else None)
    if kinematic:
        return KinematicWorld(**parts, dt=scenario.dt,
                              once=scenario.physics.detection == "step")
    return World(**parts)


def _mobile(space: pymunk.Space, ob):
    """A moving or pushable obstacle's body, shapes (and friction joints), in the space."""
    if ob.motion is not None:
        m = Mover(ob, ob.motion)
        space.add(m.body, *m.shapes)
        return m
    p = Pushed(ob, ob.pushable, space.static_body)
    space.add(p.body, *p.shapes, p.pivot, p.gear)
    return p


def _surface(s: pymunk.Shape, sc: Scenario, collision_type: int) -> None:
    """Walls and obstacles take the first group's friction and elasticity (pymunk
    multiplies the two shapes' values at a contact)."""
    s.collision_type = collision_type
    s.friction = sc.groups[0].friction
    s.elasticity = sc.groups[0].elasticity


def _place_random(space: pymunk.Space, sc: Scenario, starts: np.ndarray,
                  rng: np.random.Generator | None) -> dict[int, list]:
    """Entry index → (spec, shape) of each random obstacle (:mod:`.placement`)."""
    entries = [(k, ob) for k, ob in enumerate(sc.obstacles) if isinstance(ob, RandomObstacles)]
    if not entries:
        return {}
    if rng is None:
        rng = generator(sc.seed, "obstacles")
    return {k: place(sc, k, ob, space, starts, rng) for k, ob in entries}


def _actuated_bodies(rb: Robots, pos: np.ndarray) -> tuple[list, list, list, list]:
    """Each robot's body, kinematic control body, ``PivotJoint`` and, for a steered
    drive, ``GearJoint`` (else None), created in that
    order, robot after robot, before any shape: creation order is memory order,
    which the solver's sweep over joints and bodies streams through
    (docs/notes/performance.md). The order they are *added* to the space, and with it
    every number the physics computes, does not depend on it
    (``tests/core/test_world.py``)."""
    moment = pymunk.moment_for_circle(rb.mass, 0, rb.radius)
    drive = DriveParams.of(rb, len(pos))
    bodies, controls, joints, gears = [], [], [], []
    for i, (x, y) in enumerate(pos):
        body = pymunk.Body(rb.mass, moment)
        body.position = (float(x), float(y))
        control, joint = _actuator(body, rb.max_force)
        bodies.append(body)
        controls.append(control)
        joints.append(joint)
        gears.append(_gear(control, body, rb, drive, i))
    return bodies, controls, joints, gears


def _border(space: pymunk.Space, sc: Scenario) -> list[pymunk.Shape]:
    w, h = sc.arena.size
    t = BORDER_THICKNESS / 2
    corners = [(-t, -t), (w + t, -t), (w + t, h + t), (-t, h + t)]
    segs = []
    for a, b in zip(corners, corners[1:] + corners[:1]):
        s = pymunk.Segment(space.static_body, a, b, t)
        _surface(s, sc, WALL)
        segs.append(s)
    space.add(*segs)
    return segs


def _map_walls(space: pymunk.Space, sc: Scenario) -> list[pymunk.Shape]:
    """One static box per rectangle of ``arena.map`` (:mod:`swarmphys.spec.maps`)."""
    walls = sc.arena.map_walls()
    if walls is None:
        return []
    boxes = []
    for x0, y0, x1, y1 in walls.rects.tolist():
        s = pymunk.Poly(space.static_body, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        _surface(s, sc, WALL)
        boxes.append(s)
    space.add(*boxes)
    return boxes


def _obstacle(body: pymunk.Body, ob) -> list[pymunk.Shape]:
    if isinstance(ob, CircleObstacle):
        return [pymunk.Circle(body, ob.radius, ob.center)]
    if isinstance(ob, BoxObstacle):
        return [pymunk.Poly(body, box_corners(ob))]
    if isinstance(ob, PolygonObstacle):
        return [pymunk.Poly(body, [tuple(p) for p in ob.points])]
    if isinstance(ob, WallObstacle):
        r = ob.thickness / 2
        return [pymunk.Segment(body, a, b, r) for a, b in zip(ob.points, ob.points[1:])]
    raise TypeError(f"unhandled obstacle {type(ob).__name__}")


def check_start_apart(sc: Scenario, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, list]:
    """The start's checks that need no world: every robot inside the arena and none
    overlapping another (ScenarioError). Returns (each robot's radius, each group's first
    id, each group's formation key) for the check against the world's shapes."""
    groups = sc.groups
    radii = np.repeat([g.radius for g in groups], [g.count for g in groups])
    first = np.cumsum([0] + [g.count for g in groups])
    key = [f"{sc.group_key(k)}.formation" for k in range(len(groups))]
    w, h = sc.arena.size
    r = radii if sc.grouped else groups[0].radius
    outside = (pos[:, 0] - r < 0) | (pos[:, 0] + r > w) | (pos[:, 1] - r < 0) | \
        (pos[:, 1] + r > h)
    if np.any(outside):
        i = int(np.flatnonzero(outside)[0])
        raise ScenarioError(
            f"robot {i} at ({pos[i, 0]:.4g}, {pos[i, 1]:.4g}) with radius {radii[i]:g} is not "
            f"inside the {w:g} × {h:g} m arena",
            key=key[int(np.searchsorted(first, i, side="right")) - 1])
    check_separation(pos, r if not sc.grouped else radii,
                     key=key[0] if len(groups) == 1 else "robots")
    return radii, first, key


def _check_start(space: pymunk.Space, sc: Scenario, pos: np.ndarray) -> None:
    radii, first, key = check_start_apart(sc, pos)
    for i, p in enumerate(pos):
        ri = float(radii[i])
        q = space.point_query_nearest((float(p[0]), float(p[1])), ri, pymunk.ShapeFilter())
        if q is not None and q.distance < ri - 1e-9:
            raise ScenarioError(
                f"robot {i} at ({p[0]:.4g}, {p[1]:.4g}) overlaps an obstacle or wall "
                f"(gap {q.distance - ri:.4g} m); move the formation",
                key=key[int(np.searchsorted(first, i, side="right")) - 1])


def start_positions(scenario: Scenario, rng: np.random.Generator) -> np.ndarray:
    """(N, 2) every robot's start, m: each group's formation in id order, drawn from
    ``rng`` one group after another."""
    groups = scenario.groups
    if len(groups) == 1:
        return formation_positions(groups[0], rng, key=f"{scenario.group_key(0)}.formation")
    return np.concatenate([formation_positions(g, rng, key=f"robots.{k}.formation")
                           for k, g in enumerate(groups)])


def static_space(scenario: Scenario) -> pymunk.Space:
    """A space holding only the arena border and the obstacles: what :func:`check_start`
    tests starting positions against, built once for many seeds."""
    space = pymunk.Space(threaded=False)
    if scenario.arena.walls:
        _border(space, scenario)
    _map_walls(space, scenario)
    for ob in scenario.obstacles:
        if not isinstance(ob, RandomObstacles):
            space.add(*_obstacle(space.static_body, ob))   # moving ones where they start
    return space


def check_start(scenario: Scenario, rng: np.random.Generator,
                space: pymunk.Space | None = None,
                obstacle_rng: np.random.Generator | None = None) -> None:
    """Raise the :class:`ScenarioError` :func:`build_world` would raise with ``rng``
    (and ``obstacle_rng``), at about a quarter of its cost (no robot bodies): a sweep
    checks every seed's start.

    space: :func:`static_space` of ``scenario``, to share between seeds (random
    obstacles are placed in a fresh one).
    """
    pos = start_positions(scenario, rng)
    _check_start(space or static_space(scenario), scenario, pos)
    if has_random(scenario):
        _place_random(static_space(scenario), scenario, pos, obstacle_rng)


def random_layout(scenario: Scenario) -> dict[int, list]:
    """Entry index → the obstacles its ``random`` placement puts down in a world of
    ``scenario`` (its seed), as :func:`build_world` would, without building one: what
    the viewer draws for a recorded run."""
    if not has_random(scenario):
        return {}
    pos = start_positions(scenario, generator(scenario.seed, "formation"))
    placed = _place_random(static_space(scenario), scenario, pos, None)
    return {k: [ob for ob, _ in pairs] for k, pairs in placed.items()}
