"""Rewards: registered terms, summed with weights like the behaviors (eq. 1).

A term is ``f(outcome, params) -> (M,)``, one value per robot that acted in the
step, registered with a pydantic model of its parameters (always ``weight``).
The reward of a step is ``Σ_t weight_t · f_t``. The default, documented in
docs/guide/learning.md: progress toward the target (1 per metre), minus 1 per
new collision episode of each category, plus 10 on arrival.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ..spec.fields import Float
from ._kernels import reward_sum


@dataclass(frozen=True)
class StepOutcome:
    """What happened to the robots that acted in one step (row i: robot ``robots[i]``).

    before, after: (M,) distance from the robot's centre to the target's edge,
        ``max(0, |p − c| − r)`` m, at the start and the end of the step (0 once arrived).
    episodes, events: (M, 3) new collision episodes and contact begins of the step, by
        category in the order of :data:`~swarmphys.core.records.events.CATEGORIES` (a robot–robot
        contact counts for both).
    arrived, crashed, failed: (M,) bool, happened in this step.
    dt: the control period, s.
    """

    robots: np.ndarray
    before: np.ndarray
    after: np.ndarray
    episodes: np.ndarray
    events: np.ndarray
    arrived: np.ndarray
    crashed: np.ndarray
    failed: np.ndarray
    dt: float


class RewardParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    weight: Float = Field(1.0, ge=-1e6, le=1e6)


class ProgressParams(RewardParams):
    pass


class CollisionParams(RewardParams):
    """Penalty per new collision episode, by category."""

    robot_robot: Float = Field(1.0, ge=0, le=1e6)
    robot_obstacle: Float = Field(1.0, ge=0, le=1e6)
    robot_wall: Float = Field(1.0, ge=0, le=1e6)


class ArrivalParams(RewardParams):
    bonus: Float = Field(10.0, ge=0, le=1e6)


@dataclass(frozen=True)
class RewardEntry:
    fn: Callable[[StepOutcome, Any], np.ndarray]
    params: type[RewardParams]


REWARDS: dict[str, RewardEntry] = {}
DEFAULT_REWARD: dict[str, dict[str, Any]] = {"progress": {}, "collisions": {}, "arrival": {}}


def register_reward(name: str, params: type[RewardParams] = RewardParams):
    """Decorator: register ``fn(outcome, params) -> (M,)`` as reward term ``name``."""
    def deco(fn):
        if name in REWARDS:
            raise ValueError(f"reward term {name!r} is already registered")
        REWARDS[name] = RewardEntry(fn, params)
        return fn
    return deco


@register_reward("progress", ProgressParams)
def progress(o: StepOutcome, p: ProgressParams) -> np.ndarray:
    """Metres the robot came closer to the target's edge in the step."""
    return o.before - o.after


@register_reward("collisions", CollisionParams)
def collisions(o: StepOutcome, p: CollisionParams) -> np.ndarray:
    """Minus the new collision episodes, each category with its penalty."""
    if not o.episodes.any():
        return np.zeros(len(o.robots))
    return -(o.episodes @ np.array([p.robot_robot, p.robot_obstacle, p.robot_wall]))


@register_reward("arrival", ArrivalParams)
def arrival(o: StepOutcome, p: ArrivalParams) -> np.ndarray:
    """``bonus`` in the step the robot arrives."""
    return p.bonus * o.arrived


def _compiled_terms(terms):
    """(codes, weights, bonus, penalty) of terms that are all built-in, else None."""
    built_in = {0: progress, 1: collisions, 2: arrival}
    codes = []
    penalty = np.zeros(3)
    for fn, p in terms:
        code = next((c for c, f in built_in.items() if f is fn), None)
        if code is None:
            return None
        if code == 1:  # as collisions() builds it
            penalty = np.array([p.robot_robot, p.robot_obstacle, p.robot_wall])
        codes.append(code)
    return (np.array(codes, np.int64), np.array([p.weight for _, p in terms]),
            np.array([getattr(p, "bonus", 0.0) for _, p in terms]), penalty)


class Reward:
    """A weighted sum of reward terms, from ``{name: params}`` (empty: the default)."""

    def __init__(self, terms: Mapping[str, Mapping[str, Any]] | None = None,
                 key: str = "reward") -> None:
        terms = dict(terms or DEFAULT_REWARD)
        self.terms = []
        for name, raw in terms.items():
            if name not in REWARDS:
                raise ValueError(f"{key}.{name}: unknown reward term; expected one of "
                                 f"{', '.join(sorted(REWARDS))}")
            entry = REWARDS[name]
            try:
                params = entry.params(**(raw or {}))
            except ValidationError as e:
                err = e.errors(include_url=False)[0]
                where = ".".join(str(x) for x in err["loc"])
                raise ValueError(f"{key}.{name}.{where}: {err['msg']} (found "
                                 f"{err['input']!r})") from None
            self.terms.append((entry.fn, params))
        compiled = _compiled_terms(self.terms)
        self._codes, self._weights, self._bonus, self._penalty = compiled or (None,) * 4
        self.table = None if compiled is None else \
            np.stack([self._codes.astype(float), self._weights, self._bonus])
        """(3, terms): the codes, weights and bonuses of a compiled reward as rows, for
        :func:`~swarmphys.envs._kernels.settle`; None unless :attr:`compiled`."""

    @property
    def compiled(self) -> bool:
        """Every term is a built-in one (progress, collisions, arrival): a step's reward
        is summed by :meth:`compiled_sum` in one compiled pass."""
        return self._codes is not None

    def compiled_sum(self, before: np.ndarray, after: np.ndarray, arrived: np.ndarray,
                     episodes: np.ndarray | None) -> np.ndarray | None:
        """The reward ``self(outcome)`` gives, summed in one compiled pass in the same
        order (from 0, term by term) with the collision term as numpy computes it
        (``episodes``: None when the step had no collision). None if a term is not
        built-in or a sum is not finite."""
        if self._codes is None:
            return None
        out = np.empty(len(before))
        if reward_sum(self._codes, self._weights, self._bonus, before, after,
                      self.collision_term(episodes, len(before)), arrived, out) >= 0:
            return None
        return out

    def collision_term(self, episodes: np.ndarray | None, m: int) -> np.ndarray:
        """(m,) the collisions term before its weight, as :func:`collisions` computes it
        (``episodes``: None when the step had no collision)."""
        if episodes is None or not episodes.any():
            return np.zeros(m)
        return -(episodes @ self._penalty)

    def __call__(self, outcome: StepOutcome) -> np.ndarray:
        total = np.zeros(len(outcome.robots))
        for fn, params in self.terms:
            total += params.weight * fn(outcome, params)
        return total
