"""Behaviors: each maps the swarm's observations to one velocity per robot.

A behavior is a function ``f(obs, params) -> (N, 2) array`` of velocities in
m/s, registered under the name YAML uses for it, with a pydantic model of its
parameters (which always include ``weight``, the ``w_b`` of eq. (1)).
The controller sums ``w_b · V_b`` over the scenario's behaviors.

Adding one from Python::

    from swarmphys.spec.behaviors import BehaviorParams, register_behavior

    class SpinParams(BehaviorParams):
        speed: float = 0.1

    @register_behavior("spin", SpinParams)
    def spin(obs, p):
        rel = obs.positions - obs.leader
        return p.speed * np.stack([-rel[:, 1], rel[:, 0]], axis=1)

and then ``behaviors: {spin: {weight: 1.0, speed: 0.2}}`` in a scenario.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..core.jit import kernel
from ..errors import SwarmphysError
from .fields import Float
from .limits import MAX_GAIN, MAX_LENGTH, MAX_WEIGHT, MIN_READING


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


class BehaviorParams(BaseModel):
    """Parameters every behavior has; subclass it to add a behavior's own.

    A pydantic model: the ``behaviors.<name>`` block of a scenario is validated
    into it (unknown keys, wrong types and non-finite numbers are a
    [ScenarioError][swarmphys.ScenarioError] naming file, line and key), and
    the behavior function receives the instance. Fields are frozen; a field's
    attribute docstring becomes its description in ``swarmphys schema``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)
    weight: Float = Field(1.0, ge=0, le=MAX_WEIGHT)
    """w_b of eq. (1)."""


BehaviorFn = Callable[[Observations, Any], np.ndarray]


@dataclass(frozen=True)
class BehaviorEntry:
    name: str
    fn: BehaviorFn
    params: type[BehaviorParams]
    trusted: bool = False
    """Always returns a finite (N, 2) array (the built-in behaviors), so the
    controller need not check its output."""


_REGISTRY: dict[str, BehaviorEntry] = {}


def register_behavior(name: str, params: type[BehaviorParams] = BehaviorParams
                      ) -> Callable[[BehaviorFn], BehaviorFn]:
    """Register a behavior under the name scenarios give it (a decorator).

    A behavior is a function ``fn(obs, params)`` of the step's
    [Observations][swarmphys.Observations] and its validated parameters that
    returns an (N, 2) array of velocities, m/s, one row per row of ``obs``. The
    controller adds ``params.weight`` × that array over the scenario's
    behaviors (eq. 1) and clips each robot's sum to ``robots.max_speed``. An
    output of the wrong shape or with a non-finite value stops the run with a
    [SimulationError][swarmphys.SimulationError] naming the behavior.

    Args:
        name: the key under ``behaviors:`` in a scenario file.
        params: the behavior's parameters: [BehaviorParams][swarmphys.BehaviorParams]
            or a subclass of it.

    Returns:
        A decorator that registers ``fn`` and returns it unchanged.

    Raises:
        SwarmphysError: ``name`` is already registered.

    Examples:
        ```python
        class SwirlParams(BehaviorParams):
            speed: float = 0.1

        @register_behavior("swirl", SwirlParams)
        def swirl(obs, p):
            rel = obs.positions - obs.leader
            return p.speed * np.stack([-rel[:, 1], rel[:, 0]], axis=1)
        ```

        and then ``behaviors: {swirl: {weight: 0.5, speed: 0.2}}`` in a scenario.
    """
    return _registrar(name, params, trusted=False)


def _registrar(name: str, params: type[BehaviorParams], trusted: bool
               ) -> Callable[[BehaviorFn], BehaviorFn]:
    """register_behavior's decorator; ``trusted`` only for the built-ins (see
    :attr:`BehaviorEntry.trusted`), never for a user's behavior."""

    def deco(fn: BehaviorFn) -> BehaviorFn:
        if name in _REGISTRY:
            raise SwarmphysError(f"behavior {name!r} is already registered")
        _REGISTRY[name] = BehaviorEntry(name, fn, params, trusted=trusted)
        return fn

    return deco


def unregister_behavior(name: str) -> None:
    """Remove a registered behavior (for tests and interactive sessions)."""
    _REGISTRY.pop(name, None)


def registered_behaviors() -> dict[str, BehaviorEntry]:
    return dict(_REGISTRY)


def get_behavior(name: str) -> BehaviorEntry:
    try:
        return _REGISTRY[name]
    except KeyError:
        known = ", ".join(sorted(_REGISTRY))
        raise ValueError(f"unknown behavior {name!r}; registered: {known}") from None


def validate_behavior_params(name: str, params: Any) -> dict[str, Any]:
    """Validate one ``behaviors.<name>`` block; returns it with defaults filled in."""
    entry = get_behavior(name)
    if params is None:
        params = {}
    return entry.params.model_validate(params).model_dump()


# --- the paper's behaviors ----------------------------------------------------


class MoveToGoalParams(BehaviorParams):
    weight: Float = Field(0.2, ge=0, le=MAX_WEIGHT)
    speed: Float = Field(1.0, ge=0, le=MAX_GAIN)
    """|V_move_to_goal|, m/s."""


@_registrar("move_to_goal", MoveToGoalParams, trusted=True)
def move_to_goal(obs: Observations, p: MoveToGoalParams) -> np.ndarray:
    """``speed`` × unit vector leader → target, the same for every robot (§3)."""
    return p.speed * obs.goal_direction


class AvoidCollisionParams(BehaviorParams):
    weight: Float = Field(1.0, ge=0, le=MAX_WEIGHT)
    gain: Float = Field(0.05, ge=0, le=MAX_GAIN)
    """|V| = gain / d with d the closest reading in m, so gain is in m²/s
    (``falloff`` changes the law and so the unit)."""
    mode: Literal["perpendicular", "repulsive"] = "perpendicular"
    falloff: Literal["inverse", "inverse_square", "linear"] = "inverse"
    """|V| as a function of a reading d: ``inverse`` gain / d (the paper's "inversely
    proportional"), ``inverse_square`` gain / d² (gain in m³/s), ``linear``
    4 · gain · (R − d) / R² with R the lidar's range (gain in m²/s: the tangent of
    gain / d at d = R / 2, zero at the range) (docs/reference/model.md, "Readings of
    the paper")."""
    rays: Literal["closest", "sum"] = "closest"
    """``closest``: the closest ray's vector only (the paper). ``sum``: the sum of
    every hit ray's vector, each with the falloff of its own reading (perpendicular
    rays all turned to the side the closest ray's rule picks)."""
    side: Literal["rays", "obstacles"] = "rays"
    """The side rule of ``perpendicular``: count the hit rays on each side of the
    closest ray (``rays``), or the obstacles, runs of neighbouring hit rays
    (``obstacles``)."""


FALLOFFS = {"inverse": 0, "inverse_square": 1, "linear": 2}
"""``falloff`` → the code :func:`avoid_magnitude` takes."""

SIDE_EPS = 1e-9
"""A ray whose direction's cross product with the closest ray's is within this of 0
lies along that ray's line (the ray exactly opposite) and is on neither side. The
smallest angle between two rays (2π / :data:`~swarmphys.spec.limits.MAX_RAYS`, or
a field's width over its rays) has a sine far above it, rounding (1e-16) far below."""


# --- the arithmetic of the avoidance and of its readings ----------------------
# Each reading of the paper is one small kernel (a compiled path ports these):
# avoid_magnitude (falloff), side_of (which side a ray is on), avoid_side (the
# side rule, by rays or by obstacles), and _avoid (closest ray or the sum).


@kernel
def avoid_magnitude(d, gain, falloff, lidar_range):
    """|V_avoid| for a reading ``d``, m, floored at :data:`MIN_READING`: ``falloff`` 0
    gain / d, 1 gain / d², 2 4 · gain · (R − d) / R² (R = ``lidar_range``; 0 at or
    beyond it)."""
    d = max(d, MIN_READING)
    if falloff == 0:
        return gain / d
    if falloff == 1:
        return gain / (d * d)
    return 4.0 * gain * max(lidar_range - d, 0.0) / (lidar_range * lidar_range)


@kernel
def side_of(ck, sk, cj, sj):
    """+1 when ray j (direction (cj, sj)) is counter-clockwise of ray k's line
    (u_k × u_j > :data:`SIDE_EPS`), −1 when clockwise, 0 along it."""
    cross = ck * sj - sk * cj
    if cross > SIDE_EPS:
        return 1
    if cross < -SIDE_EPS:
        return -1
    return 0


@kernel
def avoid_side(r, c, s, k, gx, gy, by_obstacles, wrap):
    """The side rule of ``perpendicular`` for one robot: +1.0 (turn counter-clockwise
    of ray k) or −1.0. ``r``: its readings (R,); ``c``, ``s``: the rays' world
    directions; (gx, gy): its goal direction. The side with fewer hits wins: hit
    rays (``by_obstacles`` False) or obstacles, runs of hit rays neighbouring in ray
    order on one side (a run is counted at its first ray; ray R − 1 and ray 0 are
    neighbours when ``wrap``). On a tie, the perpendicular with a non-negative dot
    product with the goal direction (counter-clockwise when it is zero)."""
    rays = r.shape[0]
    ccw = cw = 0
    for j in range(rays):
        if not math.isfinite(r[j]):
            continue
        sd = side_of(c[k], s[k], c[j], s[j])
        if sd == 0:
            continue
        if by_obstacles:
            p = j - 1
            if p < 0:
                p = rays - 1 if wrap else -1
            if p >= 0 and p != j and math.isfinite(r[p]) and \
                    side_of(c[k], s[k], c[p], s[p]) == sd:
                continue  # the same obstacle as ray p
        if sd > 0:
            ccw += 1
        else:
            cw += 1
    px, py = -s[k], c[k]
    side = -1.0 if px * gx + py * gy < 0 else 1.0
    if ccw < cw:
        side = 1.0
    elif cw < ccw:
        side = -1.0
    return side


@kernel
def _avoid(readings, cos_ray, sin_ray, goal, gain, perpendicular, falloff, sum_rays,
           by_obstacles, lidar_range, wrap):
    """Per robot: the closest ray k (lowest index on ties); zero when no ray hit.
    ``closest`` (``sum_rays`` False): |V| = :func:`avoid_magnitude` of k's reading,
    away from ray k (repulsive) or perpendicular to it on the side of
    :func:`avoid_side`. ``sum``: Σ over the hit rays j, in ray order, of the same
    vector for ray j with j's reading (perpendicular: every ray turned to k's side).
    ``cos_ray``, ``sin_ray``: the rays' world directions, (1, R) shared or (N, R)
    per robot. The defaults (falloff 0, closest, by rays) are SPEC §1.3's rule."""
    n, rays = readings.shape
    shared = cos_ray.shape[0] == 1
    out = np.zeros((n, 2))
    for i in range(n):
        u = 0 if shared else i
        c, s = cos_ray[u], sin_ray[u]
        r = readings[i]
        k, d = 0, r[0]
        for j in range(1, rays):
            if r[j] < d:
                k, d = j, r[j]
        if not math.isfinite(d):
            continue
        side = 1.0
        if perpendicular:
            side = avoid_side(r, c, s, k, goal[i, 0], goal[i, 1], by_obstacles, wrap)
        if not sum_rays:
            mag = avoid_magnitude(d, gain, falloff, lidar_range)
            if perpendicular:
                out[i, 0], out[i, 1] = mag * (side * -s[k]), mag * (side * c[k])
            else:
                out[i, 0], out[i, 1] = mag * -c[k], mag * -s[k]
            continue
        vx = vy = 0.0
        for j in range(rays):
            if not math.isfinite(r[j]):
                continue
            mag = avoid_magnitude(r[j], gain, falloff, lidar_range)
            if perpendicular:
                vx += mag * (side * -s[j])
                vy += mag * (side * c[j])
            else:
                vx += mag * -c[j]
                vy += mag * -s[j]
        out[i, 0], out[i, 1] = vx, vy
    return out


@_registrar("avoid_collision", AvoidCollisionParams, trusted=True)
def avoid_collision(obs: Observations, p: AvoidCollisionParams) -> np.ndarray:
    """Magnitude ``gain / d`` for the closest reading d, floored at
    :data:`MIN_READING` (§3).

    ``perpendicular`` (the paper): perpendicular to the closest ray k, to the
    side with fewer hit rays, so head-on deadlocks are avoided (SPEC §1.3);
    on a tie, the perpendicular closer to the goal direction; on an exact
    tie, counter-clockwise. A ray j is on the counter-clockwise side when
    u_k × u_j > 0 (its direction is less than π counter-clockwise of k's:
    for a full circle of R rays, an index offset in (0, R/2)), clockwise when
    < 0; a ray along k's line (exactly opposite) is on neither side
    (:data:`SIDE_EPS`). A partial field of view counts the rays it has: a
    side it cannot see holds no hits (docs/reference/model.md).
    ``repulsive``: straight away from the closest hit, for comparison.
    ``falloff``, ``rays`` and ``side`` are the other readings of the paper
    (:class:`AvoidCollisionParams`; docs/reference/model.md, "Readings of the paper").
    """
    if len(obs.readings) == 0:
        return np.zeros((0, 2))
    perpendicular = p.mode == "perpendicular"
    falloff = FALLOFFS[p.falloff]
    if falloff == FALLOFFS["linear"] and not math.isfinite(obs.lidar_range):
        raise SwarmphysError("avoid_collision: falloff linear needs the lidar's range "
                             "(Observations.lidar_range)")
    goal = obs.goal_direction if perpendicular else np.zeros((len(obs.readings), 2))
    cos_ray, sin_ray = obs.ray_directions
    by_obstacles = p.side == "obstacles"
    return _avoid(obs.readings, cos_ray, sin_ray, goal, float(p.gain), perpendicular,
                  falloff, p.rays == "sum", by_obstacles,
                  float(obs.lidar_range), by_obstacles and rays_wrap(obs.ray_angles))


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


class KeepDistanceParams(BehaviorParams):
    weight: Float = Field(0.0, ge=0, le=MAX_WEIGHT)
    gain: Float = Field(1.0, ge=0, le=MAX_GAIN)
    """1/s: speed per metre of distance error."""
    distance: Float | None = Field(None, gt=0, le=MAX_LENGTH)
    """D_ref, m; none = each robot's distance to the leader at step 0."""


@_registrar("keep_distance", KeepDistanceParams, trusted=True)
def keep_distance(obs: Observations, p: KeepDistanceParams) -> np.ndarray:
    """``gain × (D − D_ref)`` toward the leader, D of eq. (2)."""
    ref = obs.ref_distance if p.distance is None else np.full(len(obs.positions), p.distance)
    return _keep_distance(obs.leader, obs.positions, obs.has_leader, ref, p.gain)


@kernel
def _keep_distance(leader, positions, has_leader, ref, gain):
    n = positions.shape[0]
    out = np.zeros((n, 2))
    for i in range(n):
        rx, ry = leader[i, 0] - positions[i, 0], leader[i, 1] - positions[i, 1]
        dist = np.hypot(rx, ry)
        if has_leader[i] and dist > 0:
            f = gain * (dist - ref[i]) / dist
            out[i, 0], out[i, 1] = f * rx, f * ry
    return out
