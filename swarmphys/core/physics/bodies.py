"""The physical world: the pymunk space, the bodies and shapes of the robots, their
actuators, their life cycle and their bulk state (:class:`World`).

Robots are dynamic circles. Each is driven by a kinematic *control body*
joined to it by a ``PivotJoint`` whose ``max_force`` is the actuator's
limit (pymunk's ``examples/tank.py`` idiom): the controller sets the control
body's velocity, the joint pulls the robot toward it with at most
``max_force`` newtons, and contacts push back (SPEC §1.4).

A unicycle or differential-drive robot (``robots.drive``) also has a
``GearJoint`` between the two bodies, with no positional correction and a
torque limit (:func:`torque_limit`): the control body turns at the commanded
rate ω and the gear turns the robot after it, so a contact can still push the
robot sideways and turn it. Its control body's velocity is v along the robot's
heading, re-aimed before every substep (:mod:`swarmphys.core.physics.drive`).

Collision types: robots, obstacles (circle, box, polygon) and walls (the
arena border and ``type: wall`` polylines). A world is built from a scenario by
:func:`swarmphys.core.physics.world.build_world`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch as pb

from ...errors import ArgumentError, UsageError
from ...jit import kernel
from ...sensing.lidar import robot_filter
from ...spec.scenario import MAX_LENGTH, Robots
from ..swarm.groups import Groups
from .drive import DIFFERENTIAL, DriveParams

ROBOT, OBSTACLE, WALL = 1, 2, 3
"""pymunk collision types."""


_FIELDS = pb.BodyFields.BODY_ID | pb.BodyFields.POSITION | pb.BodyFields.VELOCITY
_SPIN = pb.BodyFields.ANGLE | pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY
_AIM = pb.BodyFields.VELOCITY | pb.BodyFields.ANGULAR_VELOCITY


def batch_buffer(write: bool = False) -> pb.Buffer:
    """A ``pymunk.batch.Buffer`` whose native arrays are freed with it.

    pymunk 7 allocates a Buffer's two arrays in C and never frees them: every World
    leaked its buffers (~2 KB each reset on square9, issue 23). A buffer that
    ``pymunk.batch`` reads into (``write`` False) frees its arrays when it is collected;
    one only ever handed numpy data (``set_float_buf``, ``write`` True) gets arrays
    that Python owns, since pymunk points them at the numpy memory, which must not
    be freed from C.
    """
    from pymunk._chipmunk import ffi, lib

    buf = pb.Buffer.__new__(pb.Buffer)
    buf._float_buf = buf._int_buf = None
    if write:
        buf._float_arr = ffi.new("pmFloatArray *")
        buf._int_arr = ffi.new("pmIntArray *")
    else:
        buf._float_arr = ffi.gc(lib.pmFloatArrayNew(0), lib.pmFloatArrayFree)
        buf._int_arr = ffi.gc(lib.pmIntArrayNew(0), lib.pmIntArrayFree)
    return buf


ARENA, MAP = -1, -2
"""Entity indices of the arena border and of the walls of ``arena.map``."""


@dataclass(frozen=True)
class Entity:
    """What a shape belongs to: a robot, an obstacle, or a wall (index into its list;
    :data:`ARENA` is the arena border, :data:`MAP` the map's walls)."""

    kind: str
    index: int
    member: int = -1
    """Which obstacle of a random obstacles entry (``obstacle:k.j``); -1: none."""

    def __str__(self) -> str:
        if self.index == ARENA:
            return "wall:arena"
        if self.index == MAP:
            return "wall:map"
        if self.member >= 0:
            return f"{self.kind}:{self.index}.{self.member}"
        return f"{self.kind}:{self.index}"


class World:
    """The pymunk space and the handles swarmphys needs into it.

    Robot ``i`` is ``bodies[i]`` / ``shapes[i]``; its actuator is
    ``controls[i]`` + ``joints[i]`` (None once it no longer actuates), and
    ``gears[i]`` for a steered drive (None for a holonomic one);
    ``in_world[i]`` says whether its body is in the space.

    Robots change only through the life-cycle methods (:meth:`add`,
    :meth:`remove`, :meth:`stop_actuating`, :meth:`teleport`,
    :meth:`respawn`, :meth:`reset`, :meth:`set_max_force`), which keep the
    cached bulk state right; code that steps ``space`` directly must call
    :meth:`invalidate`.
    """

    rigid = True
    """Contacts push back (``physics.contacts: rigid``);
    :class:`swarmphys.core.physics.contacts.KinematicWorld` is the other model."""

    def __init__(self, space: pymunk.Space, robots: Robots, bodies: list[pymunk.Body],
                 shapes: list[pymunk.Circle], controls: list, joints: list,
                 entity_of: dict[pymunk.Shape, Entity],
                 obstacle_shapes: list[list[pymunk.Shape]] = (),
                 wall_shapes: list[pymunk.Shape] = (), groups: Groups | None = None,
                 gears: list | None = None, placed: dict[int, list] | None = None,
                 movers: list = (), pushed: list = (), control_dt: float = 0.0,
                 arena: tuple[float, float] | None = None) -> None:
        """A world as :func:`~swarmphys.core.physics.world.build_world` makes it, every attribute
        set here: the space and the robots' handles into it, and what the scenario put
        around them (``placed``, ``movers``, ``pushed``, ``control_dt``, ``arena``; their
        defaults: no random, moving or pushable obstacles, no walled arena)."""
        self.space = space
        self.robots = robots
        """A first-group alias: group 0's ``robots`` block (radius, mass, force limit,
        surface), whatever the other groups say; per-robot values are in :attr:`groups`."""
        self.groups = groups if groups is not None else \
            Groups((robots.model_copy(update={"count": len(bodies)}),))
        """Each robot's group and its parameters (:class:`~swarmphys.core.swarm.groups.Groups`)."""
        self.bodies = bodies
        self.shapes = shapes
        self.controls: list[pymunk.Body | None] = controls
        self.joints: list[pymunk.PivotJoint | None] = joints
        self.gears: list[pymunk.GearJoint | None] = \
            list(gears) if gears is not None else [None] * len(bodies)
        self.drive = DriveParams.of_groups(self.groups.specs, np.diff(self.groups.start))
        """Each robot's drive, its group's (:mod:`swarmphys.core.physics.drive`)."""
        self.steered = self.drive.steered
        """Some robot drives along its heading: commands become (v, ω)."""
        self._speed = np.zeros(len(bodies))  # commanded v, m/s, of steered robots
        self._omega = np.zeros(len(bodies))  # commanded ω, rad/s
        self._command = np.zeros((len(bodies), 2))  # target velocity of holonomic ones
        self._spin_buf = batch_buffer()
        self._ang: np.ndarray | None = None  # (N,) cached headings; None once stale
        self._fixed_angle = np.full(len(bodies), np.nan)
        self.entity_of = entity_of
        self.obstacle_shapes = list(obstacle_shapes)
        self.wall_shapes = list(wall_shapes)
        self.placed: dict[int, list] = dict(placed) if placed is not None else {}
        """Obstacles entry index → the obstacles its ``random`` placement put down
        (:mod:`swarmphys.core.physics.placement`), in member order."""
        self.movers: list = list(movers)
        """(entry index, :class:`~swarmphys.core.physics.obstacles.Mover`) of each moving
        obstacle."""
        self.pushed: list = list(pushed)
        """(entry index, :class:`~swarmphys.core.physics.obstacles.Pushed`) of each pushable one."""
        self.control_dt = control_dt
        """The control period, s: moving obstacles are on their path at every k × dt."""
        self.clock = 0
        """Steps the world has been stepped (moving obstacles' time is clock × dt)."""
        self._begun = -1
        self.in_world = np.ones(len(bodies), dtype=bool)
        self._read_buf, self._write_buf = batch_buffer(), batch_buffer(write=True)
        self._angle_buf = batch_buffer()
        self._rows: np.ndarray | None = None  # batch row of robot i's body (-1: none)
        self._ctl_rows: np.ndarray | None = None
        self._n_rows = 0
        self._raw: np.ndarray | None = None  # last batch read, (bodies, 4); None once stale
        self._pos: np.ndarray | None = None  # (N, 2) cached positions; None once stale
        self._vel: np.ndarray | None = None
        self._fixed = np.full((len(bodies), 2), np.nan)  # positions of static robots
        self._owner: str | None = None
        self.arena: tuple[float, float] | None = arena
        """(w, h) m of the walled arena robots must be placed in; None: anywhere finite."""

    @property
    def count(self) -> int:
        return len(self.bodies)

    @property
    def radius(self) -> float:
        """The smallest robot radius, m (the only one without groups)."""
        return float(self.groups.radius.min()) if self.count else self.robots.radius

    @property
    def radii(self) -> np.ndarray:
        """(N,) each robot's radius, m."""
        return self.groups.radius

    @property
    def max_force(self) -> float:
        """A first-group alias: group 0's actuator force limit, N (``robots.max_force``);
        robot ``i``'s own is :meth:`max_force_of`."""
        return self.robots.max_force

    def max_force_of(self, i: int) -> float:
        """Robot ``i``'s full actuator force limit, N (its group's ``max_force``)."""
        return float(self.groups.max_force[i])

    # --- bulk state (pymunk.batch) ------------------------------------------
    # Robot state is read in one batch call per physics step and cached; the
    # cache is dropped by step() and kept right by the life-cycle methods.

    @staticmethod
    def _check_step(dt, substeps) -> None:
        """:meth:`step`'s arguments, checked before pymunk sees them (every world kind)."""
        if not (isinstance(substeps, (int, np.integer)) and substeps >= 0
                and isinstance(dt, (int, float, np.integer, np.floating))
                and not isinstance(dt, bool) and not isinstance(substeps, bool)
                and 0.0 <= dt < math.inf):
            raise ArgumentError(f"step({dt!r}, {substeps!r}): expected a finite substep "
                                f"dt ≥ 0 s and a whole number of substeps ≥ 0")

    def step(self, dt: float, substeps: int) -> None:
        """Advance the physics ``substeps`` × ``space.step(dt)``; steered robots' control
        bodies are re-aimed along their headings before each (:meth:`_aim`)."""
        self._check_step(dt, substeps)
        self.begin_obstacles()
        step = self.space.step
        if self.steered:
            if self._rows is None:
                self._read()
            for k in range(substeps):
                self._aim(dt, spin=k == 0)
                step(dt)
        else:
            for _ in range(substeps):
                step(dt)
        self._end_obstacles()
        self._raw = self._pos = self._vel = self._ang = None

    def _aim(self, dt: float, spin: bool) -> None:
        """Control bodies of steered robots: velocity v along the heading the robot will
        have after the coming substep of ``dt`` s (pymunk moves bodies before it solves
        the joints, so the solved velocity is along that heading), and, when ``spin``
        (the step's first substep: it holds for the step), angular velocity ω; those of
        holonomic robots: their target velocity."""
        buf = self._spin_buf
        buf.clear()
        pb.get_space_bodies(self.space, _SPIN, buf)
        state = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 4)
        d = self.drive
        out = _aimed(state, self._rows, self._ctl_rows, d.kind, self._speed, self._omega,
                     self._command, dt, spin)
        self._write_buf.clear()
        self._write_buf.set_float_buf(out)
        pb.set_space_bodies(self.space, _AIM if spin else pb.BodyFields.VELOCITY,
                            self._write_buf)

    # --- moving and pushable obstacles (swarmphys.core.physics.obstacles) -----------------

    @property
    def moving_shapes(self) -> list[pymunk.Shape]:
        """Obstacle shapes that are not on the static body (moving or pushable)."""
        return [s for _, o in self.movers + self.pushed for s in o.shapes]

    def begin_obstacles(self) -> None:
        """Moving obstacles on their path at this step's start, with the velocities of
        the step (once per step; :meth:`step` calls it if nobody did)."""
        if self._begun == self.clock or not self.movers:
            return
        t = self.clock * self.control_dt
        for _, m in self.movers:
            m.begin(t, self.control_dt)
        self._begun = self.clock
        self._raw = None

    def _end_obstacles(self) -> None:
        if self.movers:
            self.begin_obstacles()   # a step of zero substeps still moves the clock
            t = (self.clock + 1) * self.control_dt
            for _, m in self.movers:
                m.land(t)
                self.space.reindex_shapes_for_body(m.body)
        self.clock += 1

    def obstacle_poses(self) -> np.ndarray:
        """(M, 3) x, y (m) and angle (rad) of each moving or pushable obstacle's centre,
        in the order of the obstacles list."""
        mobile = sorted(self.movers + self.pushed, key=lambda e: e[0])
        return np.array([(*o.body.position, o.body.angle) for _, o in mobile],
                        dtype=float).reshape(-1, 3)

    def obstacle_speed(self) -> float:
        """Fastest speed of any point of a moving or pushable obstacle in this step, m/s
        (0 without them): the substep rule counts it like a robot's."""
        if not (self.movers or self.pushed):
            return 0.0
        self.begin_obstacles()
        return max(o.speed for _, o in self.movers + self.pushed)

    def _read(self) -> np.ndarray:
        """All bodies' [x, y, vx, vy] rows, in pymunk's iteration order."""
        if self._raw is not None:
            return self._raw
        buf = self._read_buf
        buf.clear()
        pb.get_space_bodies(self.space, _FIELDS, buf)
        state = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, 4)
        if self._rows is None or self._n_rows != len(state):
            self._index(np.frombuffer(buf.int_buf(), dtype=np.uintp))
        self._raw = state
        return state

    def _index(self, ids: np.ndarray) -> None:
        row_of = {int(b): r for r, b in enumerate(ids)}
        self._body_rows = row_of
        self._n_rows = len(ids)
        self._rows = np.array([row_of.get(b.id, -1) for b in self.bodies], dtype=np.intp)
        self._ctl_rows = np.array([row_of.get(c.id, -1) if c is not None else -1
                                   for c in self.controls], dtype=np.intp)

    def invalidate(self) -> None:
        """Forget every cached state: call after changing bodies outside these methods."""
        self._rows = None
        self._raw = self._pos = self._vel = self._ang = None

    def _refresh(self) -> None:
        self._pos, self._vel = _gather(self._read(), self._rows, self._fixed)

    def positions(self) -> np.ndarray:
        """(N, 2) robot centres, m; NaN for robots no longer in the world.

        The array is shared until the next physics step: do not modify it.
        """
        if self._pos is None:
            self._refresh()
        return self._pos

    def velocities(self) -> np.ndarray:
        """(N, 2) robot velocities, m/s (zero for static or removed robots); shared like
        :meth:`positions`."""
        if self._vel is None:
            self._refresh()
        return self._vel

    def headings(self) -> np.ndarray:
        """(N,) robot headings: each body's angle, rad counter-clockwise from world +x,
        not wrapped (0 at the start; a holonomic disc turns only when a contact's
        friction spins it); NaN for robots no longer in the world. Read in one batch
        call and shared like :meth:`positions`."""
        if self._ang is None:
            self._read()  # the batch rows of the robots
            buf = self._angle_buf
            buf.clear()
            pb.get_space_bodies(self.space, pb.BodyFields.ANGLE, buf)
            self._ang = _gather_angles(np.frombuffer(buf.float_buf(), dtype=np.float64),
                                       self._rows, self._fixed_angle)
        return self._ang

    def set_targets(self, idx: np.ndarray, velocity: np.ndarray) -> None:
        """Robots ``idx`` pursue the target velocities ``velocity`` (M, 2) m/s: holonomic
        ones in one batch write of their control bodies; steered ones through their
        drive's (v, ω), aimed at every substep (:meth:`step`)."""
        idx, velocity = self._targets(idx, velocity)
        if self.steered:
            v, w = self.drive.commands(idx, velocity, self.headings()[idx])
            self._speed[:] = 0.0
            self._omega[:] = 0.0
            self._command[:] = 0.0
            self._speed[idx], self._omega[idx] = v, w
            self._command[idx] = velocity
            return
        state = self._read()
        vel = _with_velocities(state, self._ctl_rows[idx], np.ascontiguousarray(velocity))
        # the batch setter does not check lengths: vel has exactly one row per body
        self._write_buf.clear()
        self._write_buf.set_float_buf(vel)
        pb.set_space_bodies(self.space, pb.BodyFields.VELOCITY, self._write_buf)
        self._raw = None

    # --- life cycle of a robot ------------------------------------------------

    def add(self, position) -> int:
        """A new active robot of the last group at ``position`` (x, y) m, at rest;
        returns its index.

        It is not checked for overlaps: place it where there is room. Refused on a world
        a :class:`~swarmphys.core.simulation.Simulation` runs (:meth:`owned_by`): its
        arrays (status, leader, end rules, metrics, compiled passes) have one entry per
        robot it started with.
        """
        self._refuse_if_owned("add")
        position = self._point(position)
        i = self.count
        self.groups.grow()
        rb = self.groups.spec(i)
        body = pymunk.Body(rb.mass, pymunk.moment_for_circle(rb.mass, 0, rb.radius))
        body.position = (float(position[0]), float(position[1]))
        self.drive.append(DriveParams.of(rb, 1))
        self.steered = self.drive.steered
        control, joint = _actuator(body, rb.max_force)
        gear = _gear(control, body, rb, self.drive, i)
        shape = _robot_shape(body, rb, i)
        self.space.add(body, shape, control, joint, *([gear] if gear else []))
        self.bodies.append(body)
        self.shapes.append(shape)
        self.controls.append(control)
        self.joints.append(joint)
        self.gears.append(gear)
        self.entity_of[shape] = Entity("robot", i)
        self.in_world = np.append(self.in_world, True)
        self._fixed = np.vstack([self._fixed, np.full((1, 2), np.nan)])
        self._fixed_angle = np.append(self._fixed_angle, np.nan)
        for name in ("_speed", "_omega"):
            setattr(self, name, np.append(getattr(self, name), 0.0))
        self._command = np.vstack([self._command, np.zeros((1, 2))])
        self.invalidate()
        return i

    def stop_actuating(self, i: int) -> None:
        """Robot ``i`` becomes a static obstacle: it no longer moves or actuates."""
        i = self._robot(i)
        self._drop_actuator(i)
        body = self.bodies[i]
        if body.body_type != pymunk.Body.STATIC:
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
            body.body_type = pymunk.Body.STATIC
            self.space.reindex_shapes_for_body(body)
        self._forget(i, stays=True)

    def set_max_force(self, i: int, force: float) -> None:
        """Robot ``i``'s actuator pulls with at most ``force`` N (nothing if it has none);
        its gear's torque limit scales with it. ``force``: a finite number ≥ 0."""
        i, force = self._robot(i), self._force(force)
        if self.joints[i] is not None:
            self.joints[i].max_force = force
        if self.gears[i] is not None:
            self.gears[i].max_force = torque_limit(self.groups.spec(i), self.drive, i, force)

    def remove(self, i: int) -> None:
        """Take robot ``i`` out of the world entirely. Refused, like :meth:`add`, on a
        world a ``Simulation`` runs: the simulation takes its robots out itself
        (``on_arrival: remove``, ``vanish`` faults), with their status."""
        self._refuse_if_owned("remove")
        self._take_out(self._robot(i))

    def _take_out(self, i: int) -> None:
        """:meth:`remove` for the simulation that owns this world (and its faults)."""
        if not self.in_world[i]:
            return
        self._drop_actuator(i)
        self.space.remove(self.bodies[i], self.shapes[i])
        self.in_world[i] = False
        self._forget(i, stays=False)

    def teleport(self, i: int, position) -> None:
        """Put robot ``i`` at ``position`` (x, y) m, at rest; it keeps its actuator
        (and a static robot stays static)."""
        i, p = self._robot(i), self._point(position)
        body = self.bodies[i]
        body.position = p
        if body.body_type != pymunk.Body.STATIC:
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        if self.controls[i] is not None:
            self.controls[i].position = p
            self.controls[i].velocity = (0.0, 0.0)
            self.controls[i].angular_velocity = 0.0
        if self.in_world[i]:
            self.space.reindex_shapes_for_body(body)
        if body.body_type == pymunk.Body.STATIC:
            self._fixed[i] = p
        self.invalidate()

    def respawn(self, i: int, position) -> None:
        """Robot ``i`` back as a fresh active robot at ``position``, at rest, with a
        new actuator at the full force limit, whether it was removed, static or active."""
        i, position = self._robot(i), self._point(position)
        rb = self.groups.spec(i)
        body, shape = self.bodies[i], self.shapes[i]
        self._drop_actuator(i)
        if body.body_type != pymunk.Body.DYNAMIC:
            body.body_type = pymunk.Body.DYNAMIC
            body.mass = rb.mass
            body.moment = pymunk.moment_for_circle(rb.mass, 0, rb.radius)
        body.position = (float(position[0]), float(position[1]))
        body.velocity = (0.0, 0.0)
        body.angular_velocity = 0.0
        if self.drive.kind[i] != 0:
            body.angle = rb.formation.heading
        control, joint = _actuator(body, rb.max_force)
        gear = _gear(control, body, rb, self.drive, i)
        extra = [gear] if gear else []
        if self.in_world[i]:
            self.space.add(control, joint, *extra)
            self.space.reindex_shapes_for_body(body)
        else:
            self.space.add(body, shape, control, joint, *extra)
        self.controls[i], self.joints[i], self.gears[i] = control, joint, gear
        self.in_world[i] = True
        self._fixed[i] = np.nan
        self._fixed_angle[i] = np.nan
        self.invalidate()

    def reset(self, positions: np.ndarray) -> None:
        """Every robot respawned (:meth:`respawn`) at ``positions`` (N, 2) m.

        The robots are where a fresh world would put them, but pymunk keeps its
        contact cache and its order of bodies, so the steps that follow are not
        bit for bit those of a fresh world: :meth:`Simulation.reset
        <swarmphys.core.simulation.Simulation.reset>` builds a new one.
        """
        positions = self._points(positions, (self.count, 2), "positions")
        for i in range(self.count):
            self.respawn(i, positions[i])

    # --- what the life cycle accepts (before anything reaches pymunk) -----------
    # Chipmunk aborts the process on some values (a negative or NaN force limit), so
    # every argument is checked here and refused with an ArgumentError.

    def owned_by(self, owner: str | None) -> None:
        """Mark this world as run by ``owner`` (a ``Simulation`` says so when it builds
        it): :meth:`add` and :meth:`remove` are refused from then on."""
        self._owner = owner

    def _refuse_if_owned(self, method: str) -> None:
        if self._owner is not None:
            raise UsageError(
                f"World.{method}: this world is run by a {self._owner}, whose arrays are "
                f"sized for its {self.count} robots; build a World of your own with "
                f"build_world, or use Simulation.revive to bring a robot back")

    def _robot(self, i) -> int:
        """``i`` as a robot index: an integer 0 ≤ i < count. A negative index is
        refused rather than counted from the end (``remove(-1)`` is not the last robot)."""
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise ArgumentError(f"robot index {i!r}: expected an integer, "
                                f"not {type(i).__name__}")
        if not 0 <= i < self.count:
            have = f"robots 0 to {self.count - 1}" if self.count else "no robots"
            raise ArgumentError(f"robot index {i}: the world has {have}")
        return int(i)

    def _point(self, position) -> tuple[float, float]:
        """``position`` as a finite (x, y) in m, inside the arena when it has walls."""
        p = self._points(position, (2,), "position")
        return float(p[0]), float(p[1])

    def _points(self, value, shape: tuple, what: str) -> np.ndarray:
        """``value`` as a float array of ``shape`` of finite points (x, y) m, each
        inside the walled arena (:attr:`arena`)."""
        try:
            a = np.asarray(value)
        except (TypeError, ValueError):
            a = np.asarray(None)
        if a.dtype.kind not in "iuf" or a.shape != shape:
            got = f"shape {a.shape}" if a.dtype.kind in "iuf" else repr(value)[:60]
            raise ArgumentError(f"{what}: expected {'(x, y)' if shape == (2,) else 'an array'}"
                                f" of shape {shape} of numbers in m, got {got}")
        a = a.astype(float)
        bad = ~(np.abs(a) <= MAX_LENGTH)   # NaN and inf too
        if self.arena is not None:
            w, h = self.arena
            x, y = a.reshape(-1, 2).T
            bad |= ((x < 0) | (x > w) | (y < 0) | (y > h)).repeat(2).reshape(a.shape)
        if bad.any():
            row = np.argwhere(bad.reshape(-1, 2).any(axis=1))[0, 0]
            p = a.reshape(-1, 2)[row]
            where = f" row {row}" if a.ndim == 2 else ""
            arena = "" if self.arena is None else \
                f" inside the {self.arena[0]:g} × {self.arena[1]:g} m arena"
            raise ArgumentError(f"{what}{where} ({p[0]:g}, {p[1]:g}): expected a finite "
                                f"point{arena or f' within ±{MAX_LENGTH:g} m'}")
        return a

    def _targets(self, idx, velocity) -> tuple[np.ndarray, np.ndarray]:
        """``idx`` (M,) robot indices in range and ``velocity`` (M, 2) (non-finite
        values are the simulation's to refuse, naming the step)."""
        idx, velocity = np.asarray(idx), np.asarray(velocity)
        if idx.ndim != 1 or (idx.dtype.kind not in "iu" and len(idx)) \
                or velocity.shape != (len(idx), 2) or velocity.dtype.kind not in "iuf":
            raise ArgumentError(f"set_targets: expected (M,) robot indices and (M, 2) "
                                f"velocities in m/s, got shapes {idx.shape} and "
                                f"{velocity.shape}")
        idx = idx.astype(np.intp, copy=False)
        bad = _first_outside(idx, self.count)
        if bad >= 0:
            self._robot(int(idx[bad]))   # raises, naming it
        return idx, velocity.astype(float, copy=False)

    @staticmethod
    def _force(force) -> float:
        """``force`` as a finite number of newtons ≥ 0 (Chipmunk aborts on a negative
        or NaN limit)."""
        f = np.asarray(force) if isinstance(force, (int, float, np.number)) \
            and not isinstance(force, bool) else None
        if f is None or f.dtype.kind not in "iuf" or not np.isfinite(f) or f < 0:
            raise ArgumentError(f"force {force!r}: expected a finite number of newtons ≥ 0")
        return float(f)

    def _drop_actuator(self, i: int) -> None:
        if self.gears[i] is not None:
            self.space.remove(self.gears[i])
            self.gears[i] = None
        if self.joints[i] is not None:
            self.space.remove(self.joints[i], self.controls[i])
            self.joints[i] = self.controls[i] = None
        self._speed[i] = self._omega[i] = 0.0
        self._command[i] = 0.0

    def _forget(self, i: int, stays: bool) -> None:
        """Robot ``i`` left the batch: keep cached state of the others, fix row i."""
        if stays:
            self._fixed[i] = tuple(self.bodies[i].position)
            self._fixed_angle[i] = self.bodies[i].angle
        self._ang = None
        if self._pos is not None:
            self._pos = self._pos.copy()
            self._vel = self._vel.copy()
            self._pos[i] = self._fixed[i]
            self._vel[i] = 0.0
        self._rows = None
        self._raw = None


@kernel
def _first_outside(idx, n):
    """First k with ``idx[k]`` outside 0 … n − 1, else −1."""
    for k in range(idx.shape[0]):
        if idx[k] < 0 or idx[k] >= n:
            return k
    return -1


@kernel
def _gather(state, rows, fixed):
    """(N, 2) positions and velocities of the robots from batch rows [x, y, vx, vy];
    a robot with no row (-1) keeps its ``fixed`` position and has zero velocity."""
    n = rows.shape[0]
    pos, vel = np.empty((n, 2)), np.zeros((n, 2))
    for i in range(n):
        r = rows[i]
        if r >= 0:
            pos[i, 0], pos[i, 1] = state[r, 0], state[r, 1]
            vel[i, 0], vel[i, 1] = state[r, 2], state[r, 3]
        else:
            pos[i, 0], pos[i, 1] = fixed[i, 0], fixed[i, 1]
    return pos, vel


@kernel
def _gather_angles(angles, rows, fixed):
    """(N,) robot angles from the batch ``angles`` (bodies,); a robot with no row (−1)
    keeps its ``fixed`` angle (NaN once removed)."""
    n = rows.shape[0]
    out = np.empty(n)
    for i in range(n):
        out[i] = angles[rows[i]] if rows[i] >= 0 else fixed[i]
    return out


@kernel
def _aimed(state, rows, ctl_rows, kind, speed, omega, command, dt, spin):
    """Every body's [vx, vy, ω] (bodies, 3), or [vx, vy] (bodies, 2) unless ``spin``,
    from the batch ``state`` [angle, vx, vy, ω], with the control bodies of the robots
    replaced: a steered robot's (``kind`` ≠ 0) moves at ``speed`` along its angle after
    ``dt`` s of its present spin and turns at ``omega``; a holonomic one's moves at
    ``command``."""
    out = np.empty((state.shape[0], 3 if spin else 2))
    for b in range(state.shape[0]):
        out[b, 0], out[b, 1] = state[b, 1], state[b, 2]
        if spin:
            out[b, 2] = state[b, 3]
    for i in range(rows.shape[0]):
        c = ctl_rows[i]
        if c < 0:
            continue
        if kind[i] == 0:
            out[c, 0], out[c, 1] = command[i, 0], command[i, 1]
            if spin:
                out[c, 2] = 0.0
        else:
            r = rows[i]
            th = state[r, 0] + state[r, 3] * dt
            out[c, 0], out[c, 1] = speed[i] * math.cos(th), speed[i] * math.sin(th)
            if spin:
                out[c, 2] = omega[i]
    return out


@kernel
def _with_velocities(state, rows, velocity):
    """Every body's velocity (bodies, 2) from the batch ``state``, rows ``rows`` replaced."""
    vel = state[:, 2:4].copy()
    for k in range(rows.shape[0]):
        vel[rows[k], 0], vel[rows[k], 1] = velocity[k, 0], velocity[k, 1]
    return vel


def _actuator(body: pymunk.Body, max_force: float) -> tuple[pymunk.Body, pymunk.PivotJoint]:
    """A kinematic control body at ``body``'s position and the joint that pulls ``body``
    toward its velocity with at most ``max_force`` N (no positional correction)."""
    control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    control.position = body.position
    joint = pymunk.PivotJoint(control, body, (0, 0), (0, 0))
    joint.max_bias = 0.0
    joint.max_force = max_force
    return control, joint


def torque_limit(rb: Robots, drive: DriveParams, i: int, force: float | None = None) -> float:
    """Robot ``i``'s gear torque limit, N·m: its force limit (``force``, default
    ``max_force``) at the wheels' lever arm, b/2 for a differential drive (each wheel
    pushes with half the force, b/2 from the centre, in opposite directions) and the
    radius for a unicycle (a drive at the rim)."""
    f = rb.max_force if force is None else force
    arm = drive.half_base[i] if drive.kind[i] == DIFFERENTIAL else rb.radius
    return f * float(arm)


def _gear(control: pymunk.Body, body: pymunk.Body, rb: Robots, drive: DriveParams,
          i: int) -> pymunk.GearJoint | None:
    """The ``GearJoint`` that turns a steered robot ``i`` after its control body, with at
    most :func:`torque_limit` (no positional correction); None for a holonomic robot."""
    if drive.kind[i] == 0:
        return None
    gear = pymunk.GearJoint(control, body, 0.0, 1.0)
    gear.max_bias = 0.0
    gear.max_force = torque_limit(rb, drive, i)
    return gear


def _robot_shape(body: pymunk.Body, rb: Robots, i: int) -> pymunk.Circle:
    shape = pymunk.Circle(body, rb.radius)
    shape.friction = rb.friction
    shape.elasticity = rb.elasticity
    shape.collision_type = ROBOT
    shape.filter = robot_filter(i)
    return shape
