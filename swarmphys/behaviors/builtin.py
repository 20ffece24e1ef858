"""The paper's behaviors (§3): ``move_to_goal``, ``avoid_collision`` and
``keep_distance``, each ``f(obs, params) -> (N, 2)`` velocities, m/s, with the compiled
arithmetic of each reading. They register themselves in :mod:`swarmphys.spec.behaviors`,
which imports this module on its first look into the registry, as it would a plugin's."""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from ..errors import SwarmphysError
from ..jit import kernel
from ..sensing.observations import Observations, rays_wrap
from ..spec.behaviors import BehaviorParams, register_builtin
from ..spec.fields import Float
from ..spec.limits import MAX_GAIN, MAX_LENGTH, MAX_WEIGHT, MIN_READING

# --- the paper's behaviors ----------------------------------------------------


class MoveToGoalParams(BehaviorParams):
    weight: Float = Field(0.2, ge=0, le=MAX_WEIGHT)
    speed: Float = Field(1.0, ge=0, le=MAX_GAIN)
    """|V_move_to_goal|, m/s."""


@register_builtin("move_to_goal", MoveToGoalParams, trusted=True)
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


@kernel(inline="always")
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


@register_builtin("avoid_collision", AvoidCollisionParams, trusted=True)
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


class KeepDistanceParams(BehaviorParams):
    weight: Float = Field(0.0, ge=0, le=MAX_WEIGHT)
    gain: Float = Field(1.0, ge=0, le=MAX_GAIN)
    """1/s: speed per metre of distance error."""
    distance: Float | None = Field(None, gt=0, le=MAX_LENGTH)
    """D_ref, m; none = each robot's distance to the leader at step 0."""


@register_builtin("keep_distance", KeepDistanceParams, trusted=True)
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
