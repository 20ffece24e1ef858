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
from typing import Union

import numpy as np

from swarmphys import Observations, Scenario

from ._kernels import observe

DEFAULT_OBSERVATION = ("lidar", "target", "leader", "velocity")


Bound = Union[float, Callable[[Scenario], float]]
"""A bound of a term's entries: a number, or a function of the scenario (a group's view)."""


@dataclass(frozen=True)
class ObservationTerm:
    """fn: (obs, scenario) → (M, width(scenario)); low, high: the bounds of every entry
    (numbers or functions of the scenario)."""

    fn: Callable[[Observations, Scenario], np.ndarray]
    width: Callable[[Scenario], int]
    low: Bound
    high: Bound

    def bounds(self, scenario: Scenario) -> tuple[float, float]:
        lo, hi = self.low, self.high
        return (float(lo(scenario) if callable(lo) else lo),
                float(hi(scenario) if callable(hi) else hi))


OBSERVATION_TERMS: dict[str, ObservationTerm] = {}


def register_observation(name: str, width: Callable[[Scenario], int], low: Bound = -np.inf,
                         high: Bound = np.inf):
    """Decorator: register ``fn(obs, scenario) -> (M, width)`` as observation term ``name``;
    ``low``, ``high``: bounds of its entries, numbers or functions of the scenario (the
    robot's group's view, ``Scenario.group_view``)."""
    def deco(fn):
        if name in OBSERVATION_TERMS:
            raise ValueError(f"observation term {name!r} is already registered")
        OBSERVATION_TERMS[name] = ObservationTerm(fn, width, low, high)
        return fn
    return deco


# --- bounds of the built-in terms -------------------------------------------------------

def position_box(sc: Scenario) -> tuple[np.ndarray, np.ndarray] | None:
    """Where a robot's centre can be during an episode, (lo, hi) (2,) each, m; None when
    nothing bounds it. Starts are inside the arena (checked at build). Rigid robots in a
    walled arena stay inside it, give or take a radius of overlap; kinematic ones can
    cross walls but move at most ``max_speed · dt`` a step, ``max_steps`` steps."""
    size = np.asarray(sc.arena.size, dtype=float)
    radius = max(g.radius for g in sc.groups)
    if sc.physics.contacts == "kinematic":
        reach = max(g.max_speed for g in sc.groups) * sc.dt * sc.max_steps * (1 + 1e-9)
        return np.full(2, -reach), size + reach
    if sc.arena.walls:
        return np.full(2, -radius), size + radius
    return None


def goal_box(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """The box of every goal a robot of ``sc`` can have: its targets' centres and its
    waypoints, m."""
    pts = [np.asarray(sc.target.center, dtype=float)]
    for k, g in enumerate(sc.groups):
        pts.append(np.asarray(sc.group_target(k).center, dtype=float))
        if g.waypoints is not None:
            pts.extend(np.asarray(g.waypoints, dtype=float))
    pts = np.stack(pts)
    return pts.min(axis=0), pts.max(axis=0)


def _relative(sc: Scenario, of_goal: bool) -> float:
    """Largest |entry| of a goal − position (``of_goal``) or leader − position vector: the
    spread of :func:`position_box` (the leader is a mean of positions) and the goals."""
    box = position_box(sc)
    if box is None:
        return np.inf
    lo, hi = box
    if of_goal:
        glo, ghi = goal_box(sc)
        return float(np.max(np.maximum(ghi - lo, hi - glo)))
    return float(np.max(hi - lo))


def speed_bound(sc: Scenario) -> float:
    """Largest |component| of a robot's velocity: a kinematic robot moves at its clipped
    command (``max_speed``, within the clip's tolerance); a rigid one can be pushed
    faster than its motors drive it, and nothing bounds that (inf)."""
    if sc.physics.contacts == "kinematic":
        return max(g.max_speed for g in sc.groups) * (1 + 1e-9)
    return np.inf


@register_observation("lidar", lambda sc: sc.robots.lidar.rays, 0.0, 1.0)
def lidar(obs: Observations, sc: Scenario) -> np.ndarray:
    """Each ray's reading / ``lidar.range``: 0 touching, 1 nothing within range (never inf;
    readings are in [0, range] or inf, SPEC §1.2). Groups with fewer rays than another
    are padded with 1 (nothing seen)."""
    return np.minimum(obs.readings * (1.0 / sc.robots.lidar.range), 1.0)


@register_observation("target", lambda sc: 2, lambda sc: -_relative(sc, True),
                      lambda sc: _relative(sc, True))
def target(obs: Observations, sc: Scenario) -> np.ndarray:
    """The robot's goal − robot centre, m: its group's target centre, or the waypoint it
    is heading for (``waypoints``)."""
    goal = obs.target if obs.goals is None else obs.goals
    return goal - obs.positions


@register_observation("leader", lambda sc: 2, lambda sc: -_relative(sc, False),
                      lambda sc: _relative(sc, False))
def leader(obs: Observations, sc: Scenario) -> np.ndarray:
    """The robot's leader (eq. 3) − robot centre, m; zero when it has no leader."""
    return np.where(obs.has_leader[:, None], obs.leader - obs.positions, 0.0)


@register_observation("velocity", lambda sc: 2, lambda sc: -speed_bound(sc), speed_bound)
def velocity(obs: Observations, sc: Scenario) -> np.ndarray:
    """The robot's own velocity at the start of the step, m/s."""
    return obs.velocities


@register_observation("heading", lambda sc: 2, -1.0, 1.0)
def heading(obs: Observations, sc: Scenario) -> np.ndarray:
    """(cos θ, sin θ) of the robot's heading θ (continuous, unlike θ wrapped): where a
    unicycle or differential robot can drive; a holonomic robot's body angle, which
    only contacts' friction turns."""
    return np.stack([np.cos(obs.headings), np.sin(obs.headings)], axis=1)


class ObservationLayout:
    """The terms of one environment, resolved: width, bounds and the (M, width) builder.

    With groups, each group's rows are built with its own view of the scenario (its
    lidar, target, waypoints); a term is as wide as its widest group, narrower groups
    padded with the term's upper bound when it is finite (lidar: 1, nothing seen),
    else 0. The bounds hold for every group."""

    def __init__(self, names: Sequence[str], scenario: Scenario) -> None:
        names = tuple(names)
        unknown = [n for n in names if n not in OBSERVATION_TERMS]
        if unknown or not names:
            raise ValueError(f"observation terms {unknown or '[]'}: expected a non-empty list "
                             f"of {', '.join(sorted(OBSERVATION_TERMS))}")
        self.names = names
        self.scenario = scenario
        self.views = [scenario.group_view(k) for k in range(len(scenario.groups))]
        self.terms = [OBSERVATION_TERMS[n] for n in names]
        group_widths = [[int(t.width(v)) for v in self.views] for t in self.terms]
        widths = [max(w) for w in group_widths]
        self.slices = {}
        start = 0
        for n, w in zip(names, widths):
            self.slices[n] = slice(start, start + w)
            start += w
        self.width = start
        self.group_widths = group_widths
        """Each term's width in each group (a term's slice is as wide as the widest)."""
        bounds = [[t.bounds(v) for v in self.views] for t in self.terms]
        self.low = np.concatenate([np.full(w, min(b[0] for b in bs), np.float32)
                                   for bs, w in zip(bounds, widths)])
        self.high = np.concatenate([np.full(w, max(b[1] for b in bs), np.float32)
                                    for bs, w in zip(bounds, widths)])
        self.pad = [max(b[1] for b in bs) for bs in bounds]
        self.pad = [p if np.isfinite(p) else 0.0 for p in self.pad]
        self.wants_heading = "heading" in names
        """A term reads the headings (filled in by the environment when the lidar does
        not need them)."""

        built_in = all(OBSERVATION_TERMS[n] is _BUILT_IN_TERMS.get(n) for n in names)
        self.codes = np.array([_BUILT_IN.index(n) for n in names]
                              if built_in and not scenario.grouped
                              and scenario.robots.waypoints is None else [], dtype=np.int64)
        """The terms' codes for :func:`~swarmphys.envs._kernels.observe` (empty unless
        every term is one it computes and the robots are one group without waypoints)."""
        self.inv_range = 1.0 / scenario.groups[0].lidar.range

    @property
    def compiled(self) -> bool:
        """Every term is a built-in one: :meth:`build` is one compiled pass."""
        return len(self.codes) > 0

    def build(self, obs: Observations | tuple[Observations, ...]) -> np.ndarray:
        """(M, width) float32, one row per robot of ``obs`` (a tuple: one per group, in
        group order, which is the robots' id order)."""
        if isinstance(obs, tuple):
            return np.concatenate([self.build_group(o, k) for k, o in enumerate(obs)])
        return self.build_group(obs, 0)

    def build_group(self, obs: Observations, k: int) -> np.ndarray:
        """(M, width) float32 for the robots of group ``k`` in ``obs``."""
        out = np.empty((len(obs.positions), self.width), np.float32)
        if len(self.codes):  # built-in terms only: one compiled pass, the same numbers
            observe(self.codes, obs.readings, self.inv_range, obs.target, obs.positions,
                    obs.leader, obs.has_leader, obs.velocities, out)
            return out
        view = self.views[k]
        for t, (sl, term) in enumerate(zip(self.slices.values(), self.terms)):
            w = self.group_widths[t][k]
            out[:, sl.start:sl.start + w] = term.fn(obs, view)
            out[:, sl.start + w:sl.stop] = self.pad[t]
        return out


_BUILT_IN = ("lidar", "target", "leader", "velocity")
_BUILT_IN_TERMS = {n: OBSERVATION_TERMS[n] for n in _BUILT_IN}
