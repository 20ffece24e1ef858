"""What a learning agent observes: registered terms concatenated into one float32 vector
per robot (docs/guide/learning.md, "Observation").

A term is a function ``f(obs, scenario) -> (M, k)`` of the behaviors'
:class:`~swarmphys.Observations` (one row per active robot, world frame, SI units)
with its width ``k`` and bounds, registered under the name that
``learning.observation`` or ``parallel_env(observation=...)`` uses.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from swarmphys import Observations, Scenario

from ._kernels import observe

DEFAULT_OBSERVATION = ("lidar", "target", "leader", "velocity")


@dataclass(frozen=True)
class ObservationTerm:
    """fn: (obs, scenario) → (M, width(scenario)); low, high: the bounds of every entry."""

    fn: Callable[[Observations, Scenario], np.ndarray]
    width: Callable[[Scenario], int]
    low: float
    high: float


OBSERVATION_TERMS: dict[str, ObservationTerm] = {}


def register_observation(name: str, width: Callable[[Scenario], int], low: float = -np.inf,
                         high: float = np.inf):
    """Decorator: register ``fn(obs, scenario) -> (M, width)`` as observation term ``name``."""
    def deco(fn):
        if name in OBSERVATION_TERMS:
            raise ValueError(f"observation term {name!r} is already registered")
        OBSERVATION_TERMS[name] = ObservationTerm(fn, width, low, high)
        return fn
    return deco


@register_observation("lidar", lambda sc: sc.robots.lidar.rays, 0.0, 1.0)
def lidar(obs: Observations, sc: Scenario) -> np.ndarray:
    """Each ray's reading / ``lidar.range``: 0 touching, 1 nothing within range (never inf;
    readings are in [0, range] or inf, SPEC §1.2)."""
    return np.minimum(obs.readings * (1.0 / sc.robots.lidar.range), 1.0)


@register_observation("target", lambda sc: 2)
def target(obs: Observations, sc: Scenario) -> np.ndarray:
    """Target centre − robot centre, m."""
    return obs.target - obs.positions


@register_observation("leader", lambda sc: 2)
def leader(obs: Observations, sc: Scenario) -> np.ndarray:
    """The robot's leader (eq. 3) − robot centre, m; zero when it has no leader."""
    return np.where(obs.has_leader[:, None], obs.leader - obs.positions, 0.0)


@register_observation("velocity", lambda sc: 2)
def velocity(obs: Observations, sc: Scenario) -> np.ndarray:
    """The robot's own velocity at the start of the step, m/s."""
    return obs.velocities


class ObservationLayout:
    """The terms of one environment, resolved: width, bounds and the (M, width) builder."""

    def __init__(self, names: Sequence[str], scenario: Scenario) -> None:
        names = tuple(names)
        unknown = [n for n in names if n not in OBSERVATION_TERMS]
        if unknown or not names:
            raise ValueError(f"observation terms {unknown or '[]'}: expected a non-empty list "
                             f"of {', '.join(sorted(OBSERVATION_TERMS))}")
        self.names = names
        self.scenario = scenario
        self.terms = [OBSERVATION_TERMS[n] for n in names]
        widths = [t.width(scenario) for t in self.terms]
        self.slices = {}
        start = 0
        for n, w in zip(names, widths):
            self.slices[n] = slice(start, start + w)
            start += w
        self.width = start
        self.low = np.concatenate([np.full(w, t.low, np.float32)
                                   for t, w in zip(self.terms, widths)])
        self.high = np.concatenate([np.full(w, t.high, np.float32)
                                    for t, w in zip(self.terms, widths)])

        built_in = all(OBSERVATION_TERMS[n] is _BUILT_IN_TERMS.get(n) for n in names)
        self.codes = np.array([_BUILT_IN.index(n) for n in names] if built_in else [],
                              dtype=np.int64)
        """The terms' codes for :func:`~swarmphys.envs._kernels.observe` (empty unless
        every term is built-in)."""
        self.inv_range = 1.0 / scenario.robots.lidar.range

    @property
    def compiled(self) -> bool:
        """Every term is a built-in one: :meth:`build` is one compiled pass."""
        return len(self.codes) > 0

    def build(self, obs: Observations) -> np.ndarray:
        """(M, width) float32, one row per robot of ``obs``."""
        out = np.empty((len(obs.positions), self.width), np.float32)
        if len(self.codes):  # built-in terms only: one compiled pass, the same numbers
            observe(self.codes, obs.readings, self.inv_range, obs.target, obs.positions,
                    obs.leader, obs.has_leader, obs.velocities, out)
            return out
        for sl, term in zip(self.slices.values(), self.terms):
            out[:, sl] = term.fn(obs, self.scenario)
        return out


_BUILT_IN = ("lidar", "target", "leader", "velocity")
_BUILT_IN_TERMS = {n: OBSERVATION_TERMS[n] for n in _BUILT_IN}
