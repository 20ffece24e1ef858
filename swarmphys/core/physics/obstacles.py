"""Obstacles that move (``motion``) or can be pushed (``pushable``).

**Moving** obstacles are pymunk KINEMATIC bodies: infinite mass, they push robots and
are not pushed, and they pass through walls and fixed obstacles (Chipmunk does not
collide kinematic with static bodies). A :class:`Mover` puts its body exactly on the
path at the start of every step (position p(t_k), angle ω t_k, t_k = k dt) and gives
it the velocity (p(t_k + dt) − p(t_k)) / dt and the angular velocity ω, so pymunk
moves it along the chord during the substeps; after them it is put exactly on
p(t_k + dt), so positions are exact at every step boundary (a corner inside a step
is cut by the chord, by at most speed · dt).

The path p(t): the obstacle's centre c (:func:`~swarmphys.spec.geometry.obstacle_center`)
then the waypoints w1..wn, at ``speed`` along the polyline. ``loop``: c → w1 → … → wn
→ c, again and again; ``bounce``: c → … → wn → … → c, again and again.

**Pushable** obstacles are DYNAMIC bodies of ``mass`` (moment of a uniform body of
their shape). The floor's friction is pymunk's top-down idiom (``examples/tank.py``):
a ``PivotJoint`` and a ``GearJoint`` to the static body with no positional correction
(``max_bias = 0``), whose ``max_force`` is μ m g for the pivot, the Coulomb force of
the floor, and μ m g ρ for the gear (ρ = √(moment / mass), the radius of gyration: a
uniform floor pressure resists turning with about that lever). A push below μ m g
moves nothing; above it, the box slides and the joint brakes it by μ m g.
"""

from __future__ import annotations

import bisect
import math

import pymunk

from ...spec.scenario import Motion, Pushable, obstacle_center

GRAVITY = 9.81
"""m/s², for the floor's friction μ m g."""


class Path:
    """Position along a ``motion``'s polyline at time t, m (see the module)."""

    def __init__(self, start: tuple[float, float], motion: Motion) -> None:
        pts = [start, *[tuple(map(float, w)) for w in motion.waypoints]]
        if motion.mode == "loop":
            pts.append(start)
        self.speed = motion.speed
        self.bounce = motion.mode == "bounce"
        self.segments = []   # (a, b, length), zero-length legs dropped
        self.ends = [0.0]    # arc length at the end of each segment
        for a, b in zip(pts, pts[1:]):
            length = math.hypot(b[0] - a[0], b[1] - a[1])
            if length > 0:
                self.segments.append((a, b, length))
                self.ends.append(self.ends[-1] + length)
        self.length = self.ends[-1]

    def at(self, t: float) -> tuple[float, float]:
        """The centre at time ``t`` s."""
        s = self.speed * t
        if self.bounce:
            s = math.fmod(s, 2 * self.length)
            if s > self.length:
                s = 2 * self.length - s
        else:
            s = math.fmod(s, self.length)
        i = min(bisect.bisect_right(self.ends, s) - 1, len(self.segments) - 1)
        a, b, length = self.segments[i]
        f = (s - self.ends[i]) / length
        return (a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]))


def local_shapes(body: pymunk.Body, ob, center) -> list[pymunk.Shape]:
    """The obstacle's shapes on ``body`` in body coordinates (its centre at 0)."""
    from ...spec.scenario import BoxObstacle, CircleObstacle, box_corners

    if isinstance(ob, CircleObstacle):
        return [pymunk.Circle(body, ob.radius)]
    pts = box_corners(ob) if isinstance(ob, BoxObstacle) else [tuple(p) for p in ob.points]
    return [pymunk.Poly(body, [(x - center[0], y - center[1]) for x, y in pts])]


def _moment(ob, mass: float, shape: pymunk.Shape) -> float:
    if isinstance(shape, pymunk.Circle):
        return pymunk.moment_for_circle(mass, 0, shape.radius)
    return pymunk.moment_for_poly(mass, shape.get_vertices())


def _reach(shapes: list[pymunk.Shape]) -> float:
    """Largest distance of a shape point from the body's origin, m."""
    out = 0.0
    for s in shapes:
        if isinstance(s, pymunk.Circle):
            out = max(out, math.hypot(*s.offset) + s.radius)
        else:
            out = max(out, max(math.hypot(*v) for v in s.get_vertices()))
    return out


class Mover:
    """One moving obstacle: its kinematic body, shapes and motion."""

    def __init__(self, ob, motion: Motion) -> None:
        self.center = obstacle_center(ob)
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.body.position = self.center
        self.shapes = local_shapes(self.body, ob, self.center)
        self.path = Path(self.center, motion) if motion.waypoints is not None else None
        self.omega = float(motion.angular_velocity)
        self.reach = _reach(self.shapes)
        self.velocity = (0.0, 0.0)
        """Velocity over the coming (or last) step, m/s."""

    def pose(self, t: float) -> tuple[tuple[float, float], float]:
        """(centre, angle) at time ``t`` s."""
        p = self.path.at(t) if self.path is not None else self.center
        return p, self.omega * t

    def begin(self, t: float, dt: float) -> None:
        """Put the body at its pose at ``t`` and give it the velocities that bring it to
        its pose at ``t + dt``."""
        p, a = self.pose(t)
        q, _ = self.pose(t + dt)
        body = self.body
        body.position = p
        body.angle = a
        self.velocity = ((q[0] - p[0]) / dt, (q[1] - p[1]) / dt)
        body.velocity = self.velocity
        body.angular_velocity = self.omega

    def land(self, t: float) -> None:
        """Put the body exactly at its pose at ``t`` (the end of the step)."""
        p, a = self.pose(t)
        self.body.position = p
        self.body.angle = a

    @property
    def speed(self) -> float:
        """Fastest speed of any point of the obstacle over the step, m/s."""
        return math.hypot(*self.velocity) + abs(self.omega) * self.reach


class Pushed:
    """One pushable obstacle: its dynamic body, shapes and the floor's friction joints."""

    def __init__(self, ob, pushable: Pushable, static_body: pymunk.Body) -> None:
        self.center = obstacle_center(ob)
        m = pushable.mass
        self.body = pymunk.Body(m, 1.0)
        self.shapes = local_shapes(self.body, ob, self.center)
        self.body.moment = sum(_moment(ob, m, s) for s in self.shapes)
        self.body.position = self.center
        force = pushable.friction * m * GRAVITY
        self.pivot = pymunk.PivotJoint(static_body, self.body, (0, 0), (0, 0))
        self.gear = pymunk.GearJoint(static_body, self.body, 0.0, 1.0)
        for joint, limit in ((self.pivot, force),
                             (self.gear, force * math.sqrt(self.body.moment / m))):
            joint.max_bias = 0.0
            joint.max_force = limit
        self.reach = _reach(self.shapes)

    @property
    def displacement(self) -> float:
        """Distance of its centre from where it started, m."""
        p = self.body.position
        return math.hypot(p[0] - self.center[0], p[1] - self.center[1])

    @property
    def speed(self) -> float:
        """Fastest speed of any point of the obstacle now, m/s."""
        return math.hypot(*self.body.velocity) + abs(self.body.angular_velocity) * self.reach
