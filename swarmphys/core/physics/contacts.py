"""The kinematic contact model (``physics.contacts: kinematic``), the class of the
paper's own Python/Pygame simulator.

Each active robot's position advances by exactly its clipped command × dt
(``p ← p + V·dt``, eq. 4's V); nothing pushes back. Robots, obstacles and
walls stay pymunk shapes, so the lidar and the queries are those of the rigid
model, and contacts are still found by pymunk: the robots are dynamic bodies
whose velocity pymunk never sees (it stays zero), their positions are written
before each substep, and :class:`swarmphys.core.records.events.CollisionRecorder` rejects
every contact in its *begin* callback (``arbiter.process_collision = False``),
so the solver never acts while begin and separate are still reported. Counting,
episodes and the crash policy are the rigid model's.

Substeps only serve detection: a robot must not pass through another robot or
a thin wall between two samples. With no body moving more than half a radius
per substep (SPEC §1.5's rule, ``n = ceil(2 v dt / r)`` for the fastest
command v, so that two robots head-on close by at most one radius) every
crossing of another robot is seen, and so is every contact whose overlap depth
reaches 1.6 % of the radius (docs/reference/model.md). In the paper's scenario
(v ≤ 0.3 m/s, dt = 0.1 s, r = 0.1 m) that is one substep per step.
``physics.detection: step`` (a reading of the paper) takes one substep whatever the
speeds, as a Pygame loop that moves every robot and then tests overlaps.

Steered drives (``robots.drive``: unicycle, differential) follow the same rule
as in the rigid model, integrated exactly as the paper's simulator would: each
step the heading advances by ω·dt, then the position by v·dt along the new
heading (semi-implicit Euler, as pymunk integrates the rigid model), so the
robot never moves sideways.

Faults: ``motor_weak`` scales the robot's top speed by ``factor`` (a kinematic
robot has no force limit; its top speed is the only motor property it has).
"""

from __future__ import annotations

import numpy as np
import pymunk
import pymunk.batch as pb

from ...jit import kernel
from ...spec.scenario import Robots
from ..swarm.controller import clip_speed
from .bodies import World, batch_buffer
from .substeps import detection_rule


def free_bodies(rb: Robots, pos: np.ndarray) -> tuple[list, list, list]:
    """Each robot's dynamic body at its start, with no actuator (no control body, no
    joint): the kinematic model moves it by writing its position."""
    moment = pymunk.moment_for_circle(rb.mass, 0, rb.radius)
    bodies = []
    for x, y in pos:
        body = pymunk.Body(rb.mass, moment)
        body.position = (float(x), float(y))
        bodies.append(body)
    return bodies, [None] * len(bodies), [None] * len(bodies)


class KinematicWorld(World):
    """A :class:`World` whose robots move by ``p + V·dt`` and never push.

    ``velocities()`` is each robot's velocity in the last step (its applied
    command; zero once it no longer moves), not pymunk's, which stays zero.
    The life-cycle methods are the rigid world's, without actuators.
    """

    rigid = False

    def __init__(self, *args, dt: float, once: bool = False, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.dt = dt
        """Control period, s: a step moves a robot by exactly velocity × dt."""
        self.once = once
        """Contacts are looked for once per step, at its end (``physics.detection: step``)."""
        self.speed_limit = self.groups.max_speed.copy()
        """(N,) each robot's top speed, m/s (``motor_weak`` lowers it)."""
        self._applied = np.zeros((self.count, 2))
        self._heading = np.array([b.angle for b in self.bodies], dtype=float)  # formation.heading
        self._next_heading: np.ndarray | None = None
        self._weakened = False
        self._pos_write = batch_buffer(write=True)

    def velocities(self) -> np.ndarray:
        """(N, 2) the velocity each robot moved at in the last step, m/s; shared."""
        return self._applied

    def velocity_of(self, shape: pymunk.Shape) -> pymunk.Vec2d:
        """Velocity of the body of ``shape`` in this step, m/s (zero but for moving robots
        and moving obstacles)."""
        e = self.entity_of[shape]
        if e.kind != "robot":
            for _, m in self.movers:
                if m.body is shape.body:
                    return pymunk.Vec2d(*m.velocity)
            return pymunk.Vec2d(0.0, 0.0)
        v = self._applied[e.index]
        return pymunk.Vec2d(float(v[0]), float(v[1]))

    def headings(self) -> np.ndarray:
        """(N,) robot headings, rad; NaN for robots no longer in the world."""
        return np.where(self.in_world, self._heading, np.nan)

    def set_targets(self, idx: np.ndarray, velocity: np.ndarray) -> None:
        """Robots ``idx`` move at ``velocity`` (m/s, already clipped to ``max_speed``)
        during the next step, steered ones at their drive's v along the heading that ω
        turns them to; a weakened motor clips it further to its top speed."""
        idx, v = self._targets(idx, velocity)
        if self.steered:
            speed, omega = self.drive.commands(idx, v, self._heading[idx])
            turned = self._heading.copy()
            turned[idx] += omega * self.dt
            steered = (self.drive.kind[idx] != 0)[:, None]
            along = speed[:, None] * np.stack([np.cos(turned[idx]), np.sin(turned[idx])], 1)
            v = np.where(steered, along, v)
            self._next_heading = turned
        if self._weakened:
            v = clip_speed(v, self.speed_limit[idx])
        self._applied[:] = 0.0
        self._applied[idx] = v

    def set_max_force(self, i: int, force: float) -> None:
        """``motor_weak``: the top speed scales as the force limit would."""
        i, force = self._robot(i), self._force(force)
        self.speed_limit[i] = self.groups.max_speed[i] * force / self.groups.max_force[i]
        self._weakened = True

    def add(self, position) -> int:
        i = super().add(position)
        self._drop_actuator(i)
        self.invalidate()
        self.speed_limit = np.append(self.speed_limit, self.groups.max_speed[i])
        self._applied = np.vstack([self._applied, np.zeros((1, 2))])
        self._heading = np.append(self._heading, 0.0)
        return i

    def respawn(self, i: int, position) -> None:
        super().respawn(i, position)
        self._drop_actuator(i)
        self.invalidate()
        self.speed_limit[i] = self.groups.max_speed[i]
        self._applied[i] = 0.0
        self._heading[i] = self.groups.spec(i).formation.heading

    def detection_substeps(self) -> int:
        """Substeps this step needs so that no robot moves more than half a radius
        in one: ``max(1, ceil(2 v dt / r))``, v the fastest applied speed; 1 with
        ``physics.detection: step`` (the Pygame loop: move, then test overlaps);
        :func:`swarmphys.core.physics.substeps.detection_rule`."""
        fastest = 0.0 if self.once else max(_fastest(self._applied), self.obstacle_speed())
        return detection_rule(fastest, self.dt, self.radius, self.once)

    def step(self, dt: float, substeps: int) -> None:
        """Move every robot by velocity × ``self.dt`` in ``substeps`` equal parts,
        letting pymunk detect contacts after each; the last part lands exactly on
        ``p + V·dt``. ``dt`` (= ``self.dt / substeps``) is pymunk's substep."""
        self._check_step(dt, substeps)
        self.begin_obstacles()
        state = self._read()
        rows, velocity = self._rows, self._applied
        if self.movers:   # moved by their written positions too, not by pymunk
            rows = np.concatenate([rows, [self._row_of(m.body) for _, m in self.movers]])
            velocity = np.vstack([velocity, [m.velocity for _, m in self.movers]])
            for _, m in self.movers:
                m.body.velocity = (0.0, 0.0)
        space_step = self.space.step
        buf = self._pos_write
        for k in range(1, substeps + 1):
            buf.clear()
            buf.set_float_buf(_positions(state, rows, velocity, self.dt, k, substeps))
            pb.set_space_bodies(self.space, pb.BodyFields.POSITION, buf)
            space_step(dt)
        self._end_obstacles()
        self._raw = self._pos = self._vel = None
        if self._next_heading is not None:
            self._heading, self._next_heading = self._next_heading, None

    def _row_of(self, body: pymunk.Body) -> int:
        """The batch row of ``body`` (after :meth:`_read`)."""
        return self._body_rows[body.id]

    def _forget(self, i: int, stays: bool) -> None:
        self._applied[i] = 0.0
        super()._forget(i, stays)


@kernel
def _fastest(velocity):
    """Largest row norm of (N, 2) ``velocity``, m/s."""
    fastest = 0.0
    for i in range(velocity.shape[0]):
        fastest = max(fastest, np.hypot(velocity[i, 0], velocity[i, 1]))
    return fastest


@kernel
def _positions(state, rows, velocity, dt, k, n):
    """Every body's position (bodies, 2) after part ``k`` of ``n`` of the step: the
    batch ``state`` [x, y, vx, vy] with robot i's row (``rows[i]``, −1: none) moved
    by ``velocity[i] · dt · k / n``; at ``k == n`` exactly ``p + velocity · dt``,
    the arithmetic of numpy's ``p + v * dt``."""
    out = np.empty((state.shape[0], 2))
    for r in range(state.shape[0]):
        out[r, 0], out[r, 1] = state[r, 0], state[r, 1]
    frac = k / n
    for i in range(rows.shape[0]):
        r = rows[i]
        if r < 0:
            continue
        mx, my = velocity[i, 0] * dt, velocity[i, 1] * dt
        if k == n:
            out[r, 0], out[r, 1] = state[r, 0] + mx, state[r, 1] + my
        else:
            out[r, 0], out[r, 1] = state[r, 0] + mx * frac, state[r, 1] + my * frac
    return out
