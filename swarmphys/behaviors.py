"""Behaviors: each maps the swarm's observations to one velocity per robot.

A behavior is a function ``f(obs, params) -> (N, 2) array`` of velocities in
m/s, registered under the name YAML uses for it, with a pydantic model of its
parameters (which always include ``weight``, the ``w_b`` of eq. (1)).
The controller sums ``w_b · V_b`` over the scenario's behaviors.

Adding one from Python::

    from swarmphys.behaviors import BehaviorParams, register_behavior

    class SpinParams(BehaviorParams):
        speed: float = 0.1

    @register_behavior("spin", SpinParams)
    def spin(obs, p):
        rel = obs.positions - obs.leader
        return p.speed * np.stack([-rel[:, 1], rel[:, 0]], axis=1)

and then ``behaviors: {spin: {weight: 1.0, speed: 0.2}}`` in a scenario.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .errors import SwarmphysError

MIN_READING = 1e-3
"""Readings are floored at 1 mm before ``gain / d`` (SPEC §1.3)."""


@dataclass(frozen=True)
class Observations:
    """What the behaviors see at one step, for the N active robots (rows).

    positions: (N, 2) robot centres, m.
    velocities: (N, 2) current robot velocities, m/s.
    readings: (N, R) lidar surface distances, m; ``inf`` where a ray saw nothing.
    ray_angles: (R,) ray directions in the world frame, rad (ray 0 along +x).
    leader: (N, 2) each robot's leader position (eq. 3); rows are meaningless
        where ``has_leader`` is False.
    has_leader: (N,) bool.
    target: (2,) target centre, m.
    ref_distance: (N,) each robot's distance to the leader at step 0 (eq. 2).
    """

    positions: np.ndarray
    velocities: np.ndarray
    readings: np.ndarray
    ray_angles: np.ndarray
    leader: np.ndarray
    has_leader: np.ndarray
    target: np.ndarray
    ref_distance: np.ndarray

    @cached_property
    def goal_direction(self) -> np.ndarray:
        """(N, 2) unit vectors leader → target; zero without a leader or at the target."""
        d = self.target[None, :] - self.leader
        norm = np.hypot(d[:, 0], d[:, 1])
        ok = self.has_leader & (norm > 0)
        out = np.zeros_like(d)
        out[ok] = d[ok] / norm[ok, None]
        return out


class BehaviorParams(BaseModel):
    """Parameters every behavior has; subclass to add more."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)
    weight: float = Field(1.0, ge=0)
    """w_b of eq. (1)."""


BehaviorFn = Callable[[Observations, Any], np.ndarray]


@dataclass(frozen=True)
class BehaviorEntry:
    name: str
    fn: BehaviorFn
    params: type[BehaviorParams]


_REGISTRY: dict[str, BehaviorEntry] = {}


def register_behavior(name: str, params: type[BehaviorParams] = BehaviorParams):
    """Decorator: make ``fn`` usable from YAML as ``behaviors: {name: {...}}``."""

    def deco(fn: BehaviorFn) -> BehaviorFn:
        if name in _REGISTRY:
            raise SwarmphysError(f"behavior {name!r} is already registered")
        _REGISTRY[name] = BehaviorEntry(name, fn, params)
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
    weight: float = Field(0.2, ge=0)
    speed: float = Field(1.0, ge=0)
    """|V_move_to_goal|, m/s."""


@register_behavior("move_to_goal", MoveToGoalParams)
def move_to_goal(obs: Observations, p: MoveToGoalParams) -> np.ndarray:
    """``speed`` × unit vector leader → target, the same for every robot (§3)."""
    return p.speed * obs.goal_direction


class AvoidCollisionParams(BehaviorParams):
    weight: float = Field(1.0, ge=0)
    gain: float = Field(0.05, ge=0)
    """|V| = gain / d with d the closest reading in m, so gain is in m²/s."""
    mode: Literal["perpendicular", "repulsive"] = "perpendicular"


def _closest(readings: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index of the closest ray (lowest index on ties), its floored reading, and a hit mask."""
    k = np.argmin(readings, axis=1)
    d = readings[np.arange(len(readings)), k]
    hit = np.isfinite(d)
    return k, np.maximum(d, MIN_READING), hit


def perpendicular_side(readings: np.ndarray, k: np.ndarray, goal: np.ndarray,
                       angles: np.ndarray) -> np.ndarray:
    """+1 to turn counter-clockwise of ray k, −1 clockwise (SPEC §1.3).

    The side with fewer hit rays wins; on a tie, the perpendicular closer to
    the goal direction; on an exact tie, counter-clockwise. A ray is on the
    counter-clockwise side when its index offset from k is in (0, R/2);
    the ray exactly opposite (even R) is on neither side.
    """
    n, r = readings.shape
    offset = (np.arange(r)[None, :] - k[:, None]) % r
    hits = np.isfinite(readings)
    ccw = np.sum(hits & (offset > 0) & (2 * offset < r), axis=1)
    cw = np.sum(hits & (2 * offset > r), axis=1)
    theta = angles[k]
    perp_ccw = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    goal_dot = np.einsum("ij,ij->i", perp_ccw, goal)
    side = np.where(goal_dot < 0, -1.0, 1.0)
    side = np.where(ccw < cw, 1.0, np.where(cw < ccw, -1.0, side))
    return side


@register_behavior("avoid_collision", AvoidCollisionParams)
def avoid_collision(obs: Observations, p: AvoidCollisionParams) -> np.ndarray:
    """Magnitude ``gain / d`` for the closest reading d (§3).

    ``perpendicular`` (the paper): perpendicular to the closest ray, toward
    the side with fewer obstacles so head-on deadlocks are avoided.
    ``repulsive``: straight away from the closest hit, for comparison.
    """
    out = np.zeros((len(obs.readings), 2))
    if out.size == 0:
        return out
    k, d, hit = _closest(obs.readings)
    theta = obs.ray_angles[k]
    mag = p.gain / d
    if p.mode == "repulsive":
        direction = -np.stack([np.cos(theta), np.sin(theta)], axis=1)
    else:
        side = perpendicular_side(obs.readings, k, obs.goal_direction, obs.ray_angles)
        direction = side[:, None] * np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    out[hit] = mag[hit, None] * direction[hit]
    return out


class KeepDistanceParams(BehaviorParams):
    weight: float = Field(0.0, ge=0)
    gain: float = Field(1.0, ge=0)
    """1/s: speed per metre of distance error."""
    distance: float | None = Field(None, gt=0)
    """D_ref, m; none = each robot's distance to the leader at step 0."""


@register_behavior("keep_distance", KeepDistanceParams)
def keep_distance(obs: Observations, p: KeepDistanceParams) -> np.ndarray:
    """``gain × (D − D_ref)`` toward the leader, D of eq. (2)."""
    rel = obs.leader - obs.positions
    dist = np.hypot(rel[:, 0], rel[:, 1])
    ref = obs.ref_distance if p.distance is None else np.full_like(dist, p.distance)
    ok = obs.has_leader & (dist > 0)
    out = np.zeros_like(rel)
    out[ok] = (p.gain * (dist[ok] - ref[ok]) / dist[ok])[:, None] * rel[ok]
    return out
