"""What the behaviors read at one step (:class:`Observations`: one row per active
robot), and the rays' world-frame directions, which the lidar casts along and
``avoid_collision`` turns from. :func:`swarmphys.sensing.observe.observe` fills them;
every behavior and controller reads them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..jit import kernel


@dataclass(frozen=True)
class Observations:
    """What the behaviors see at one step: one row per active robot.

    Row ``i`` of every per-robot array is the same robot; N is the number of
    active robots this step (robots that arrived, crashed or failed are left
    out), R the number of lidar rays. World frame: x right, y up, angles
    counter-clockwise in radians. A behavior registered from Python gets them
    read-only (:meth:`read_only`): writing into an array raises.

    Attributes:
        positions: (N, 2) robot centres, m.
        velocities: (N, 2) robot velocities at the start of the step, m/s.
        readings: (N, R) lidar readings: distance from the robot's surface to
            the first shape hit, m, with the scenario's noise and dropout;
            ``inf`` where a ray saw nothing within range.
        ray_angles: (R,) ray directions in the lidar's frame, rad (``robots.lidar``'s
            field of view; by default ray 0 along +x).
        leader: (N, 2) each robot's leader position, m (eq. 3: the mean of the
            active robots it hears); meaningless where ``has_leader`` is False.
        has_leader: (N,) bool: the robot has a leader to steer by.
        target: (2,) target centre, m.
        ref_distance: (N,) each robot's distance to its leader at step 0, m
            (``D_ref`` of eq. 2).
        goals: (N, 2) each robot's current goal, m, when the robots' goals differ
            (waypoints): ``move_to_goal`` then points from each robot's leader to its
            own goal, and ``target`` is the last waypoint. None: every goal is ``target``.
        headings: (N,) each robot's heading, rad from +x, when the lidar is in the
            robot's frame (``robots.lidar.frame: robot``): ray j of robot i then
            points at ``headings[i] + ray_angles[j]`` in the world. None: the
            lidar is in the world frame and ``ray_angles`` are world angles.
        lidar_range: the lidar's range from the robot's surface, m (every reading is
            below it); ``inf`` when not known (``avoid_collision``'s ``falloff:
            linear`` needs it).
        extra: the fields of the group's registered sensors
            (:mod:`swarmphys.sensing.protocol`), field name → array with one row per
            robot, also read as attributes (``obs.<field>``); None: none.
    """

    positions: np.ndarray
    velocities: np.ndarray
    readings: np.ndarray
    ray_angles: np.ndarray
    leader: np.ndarray
    has_leader: np.ndarray
    target: np.ndarray
    ref_distance: np.ndarray
    goals: np.ndarray | None = None
    headings: np.ndarray | None = None
    lidar_range: float = math.inf
    extra: dict[str, np.ndarray] | None = None

    def __getattr__(self, name: str):
        """A registered sensor's field (:attr:`extra`), as ``obs.<field>``."""
        extra = self.__dict__.get("extra") if not name.startswith("__") else None
        if extra and name in extra:
            return extra[name]
        raise AttributeError(f"{type(self).__name__!s} has no field {name!r}"
                             + ("" if not extra else f"; sensor fields: {sorted(extra)}"))

    @cached_property
    def ray_directions(self) -> tuple[np.ndarray, np.ndarray]:
        """World-frame cos and sin of every ray (:func:`ray_directions`): (1, R) shared
        by every robot in the world frame, (N, R) in the robot frame."""
        return ray_directions(self.ray_angles, self.headings)

    def read_only(self) -> Observations:
        """These observations with every array a read-only view (no data copied), as a
        behavior registered from Python receives them: the arrays are the run's own
        state (the target, the lidar's angles, the world's velocities, the cached ray
        directions shared by every run in the process), which a behavior writing in
        place would change for the rest of the run, and later runs
        (docs/reference/api.md). Writing into one raises numpy's ``ValueError``."""
        return _ReadOnly(**{f: getattr(self, f) for f in _ARRAY_FIELDS},
                         lidar_range=self.lidar_range, extra=self.extra)

    @cached_property
    def goal_direction(self) -> np.ndarray:
        """(N, 2) unit vectors from each robot's leader to its goal (the direction of
        ``move_to_goal``); zero rows without a leader or with the leader on the goal."""
        if self.goals is not None:
            return _goal_directions(self.goals, self.leader, self.has_leader)
        return _goal_direction(self.target, self.leader, self.has_leader)


_ARRAY_FIELDS = ("positions", "velocities", "readings", "ray_angles", "leader", "has_leader",
                 "target", "ref_distance", "goals", "headings")
"""Every field of :class:`Observations` (all arrays, or None)."""


@dataclass(frozen=True)
class _ReadOnly(Observations):
    """:meth:`Observations.read_only`: read-only views, derived arrays read-only too.

    Built-in behaviors and the compiled passes get the plain form: numba dispatches
    a read-only array about twice as slowly, and they write nothing."""

    def __post_init__(self) -> None:
        for name in _ARRAY_FIELDS:
            a = getattr(self, name)
            if a is not None:
                object.__setattr__(self, name, read_only(a))
        if self.extra:
            object.__setattr__(self, "extra", {k: read_only(a) for k, a in self.extra.items()})

    @cached_property
    def ray_directions(self) -> tuple[np.ndarray, np.ndarray]:
        cos, sin = ray_directions(self.ray_angles, self.headings)
        return read_only(cos), read_only(sin)

    @cached_property
    def goal_direction(self) -> np.ndarray:
        return read_only(Observations.goal_direction.func(self))

    def read_only(self) -> Observations:
        return self


def read_only(a) -> np.ndarray:
    """A read-only view of ``a`` (the data is not copied; ``a`` itself stays writable)."""
    v = np.asarray(a).view()
    v.flags.writeable = False
    return v


# The kernels below are the behaviors' arithmetic compiled (numba): a swarm of
# nine robots would otherwise spend more time in numpy's per-call overhead than
# in the physics. Each evaluates, per robot, the expressions the numpy form
# would (same operations, same order), so results do not depend on the form.


@kernel
def _goal_directions(goals, leader, has_leader):
    """:func:`_goal_direction` toward each row's own goal."""
    n = leader.shape[0]
    out = np.zeros((n, 2))
    for i in range(n):
        dx, dy = goals[i, 0] - leader[i, 0], goals[i, 1] - leader[i, 1]
        norm = np.hypot(dx, dy)
        if has_leader[i] and norm > 0:
            out[i, 0], out[i, 1] = dx / norm, dy / norm
    return out


@kernel
def _goal_direction(target, leader, has_leader):
    n = leader.shape[0]
    out = np.zeros((n, 2))
    for i in range(n):
        dx, dy = target[0] - leader[i, 0], target[1] - leader[i, 1]
        norm = np.hypot(dx, dy)
        if has_leader[i] and norm > 0:
            out[i, 0], out[i, 1] = dx / norm, dy / norm
    return out


def rays_wrap(angles: np.ndarray) -> bool:
    """Ray R − 1 and ray 0 are neighbours: the gap between them (through 2π) is the
    rays' own spacing (a full circle, or a field of view one spacing short of it)."""
    n = len(angles)
    if n < 3:
        return False
    step = float(angles[1] - angles[0])
    gap = float(angles[0]) + 2 * math.pi - float(angles[-1])
    return abs(gap - step) <= 1e-9 * max(1.0, abs(step))


_TRIG: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}


def ray_directions(angles: np.ndarray, headings: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray]:
    """World-frame cos and sin of rays at ``angles`` (R,) rad.

    ``headings`` None (a world-frame lidar): (1, R) each, computed once per set of
    angles and shared by every run in the process (do not modify: behaviors get
    read-only views, :meth:`Observations.read_only`). ``headings`` (N,) rad (robot frame): (N, R),
    ray j of robot i at ``headings[i] + angles[j]``; a heading of 0 gives the
    world frame's values bit for bit. The lidar casts along these and
    ``avoid_collision`` turns from them, so both use the same directions.
    """
    if headings is None:
        key = angles.tobytes()
        trig = _TRIG.get(key)
        if trig is None:
            trig = _TRIG[key] = (np.cos(angles)[None, :], np.sin(angles)[None, :])
        return trig
    a = np.asarray(headings, dtype=np.float64)[:, None] + angles[None, :]
    return np.cos(a), np.sin(a)
