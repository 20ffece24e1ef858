"""When a run ends (SPEC §1.8): one small object per rule, checked in a fixed order
by :class:`EndRules`, the one place that decides. See :mod:`swarmphys.core.swarm.status`
for the reasons and which of them *terminate* and which *truncate* a run.

A rule's ``reached(sim, swarm)`` sees the simulation and a :class:`Swarm`
tally counted once per decision.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ...jit import kernel
from .status import ALL_ARRIVED, ALL_DONE, MAX_STEPS, STALL


class Swarm(NamedTuple):
    """Who is left, counted once for all rules."""

    active: np.ndarray
    """(N,) bool: the robots still in the swarm."""
    count: int
    """How many are active."""
    not_arrived: int
    """How many of them have not arrived."""

    @classmethod
    def of(cls, active: np.ndarray, arrival_step: np.ndarray) -> Swarm:
        return cls(active, *_tally(active, arrival_step))


class NoneActive:
    """Terminated: no robot is active. Also checked at the start of a step, after the
    faults due, so that a swarm the faults emptied takes no further step."""

    reason = ALL_DONE
    at_start = True

    def reached(self, sim, swarm: Swarm) -> bool:
        return swarm.count == 0


class AllArrived:
    """Terminated: robots are active and every one of them has arrived
    (``on_arrival: continue`` keeps arrived robots active)."""

    reason = ALL_ARRIVED
    at_start = False

    def reached(self, sim, swarm: Swarm) -> bool:
        return swarm.not_arrived == 0


class MaxSteps:
    """Truncated: ``steps`` control steps have run."""

    reason = MAX_STEPS
    at_start = False

    def __init__(self, steps: int) -> None:
        self.steps = steps

    def reached(self, sim, swarm: Swarm) -> bool:
        return sim.steps >= self.steps


class Stall:
    """Truncated: no active robot moved more than ``distance`` m over the last
    ``steps`` steps.

    Keeps the positions of the last ``steps`` + 1 steps in a ring
    (N × steps × 16 bytes: 80 MB for 10,000 robots × 500 steps).
    """

    reason = STALL
    at_start = False

    def __init__(self, steps: int, distance: float, positions: np.ndarray) -> None:
        self.window = steps
        self.distance = distance
        self._ring = np.empty((steps + 1, *positions.shape))
        self.reset(positions)

    @property
    def ring(self) -> np.ndarray:
        """The window's positions, (``steps`` + 1, N, 2), m: step k's in row
        k mod (``steps`` + 1). A path that books the steps in its own compiled pass
        (the small step, the compiled step) fills this array in place, so the rule
        reads the same window whichever path took the steps."""
        return self._ring

    def reset(self, positions: np.ndarray) -> None:
        """Start the window over from ``positions`` (N, 2), m."""
        self._ring[:] = positions

    def reached(self, sim, swarm: Swarm) -> bool:
        ring, k = self._ring, sim.steps
        ring[k % len(ring)] = sim.positions
        if k < self.window:
            return False
        before = ring[(k - self.window) % len(ring)]
        return _still(sim.positions, before, swarm.active, self.distance)


class EndRules:
    """The end rules of a run in the order they are checked; the first that is
    reached gives the end reason.

    A stall window as long as the run or longer is left out: ``max_steps``
    ends the run first, and its ring would only cost memory.
    """

    def __init__(self, rules: list) -> None:
        self.rules = list(rules)
        self._at_start = [r for r in self.rules if r.at_start]

    @classmethod
    def of(cls, scenario, positions: np.ndarray, *, stall: bool = True) -> EndRules:
        """The scenario's rules; ``stall=False`` leaves the stall rule out."""
        rules = [NoneActive(), AllArrived(), MaxSteps(scenario.max_steps)]
        if stall and scenario.stall.steps < scenario.max_steps:
            rules.append(Stall(scenario.stall.steps, scenario.stall.distance, positions))
        return cls(rules)

    def decide(self, sim, active: np.ndarray, *, at_start: bool = False) -> str | None:
        """The reason the run ends now, or None (``at_start``: only the rules
        checked before a step's physics)."""
        swarm = Swarm.of(active, sim.arrival_step)
        for rule in self._at_start if at_start else self.rules:
            if rule.reached(sim, swarm):
                return rule.reason
        return None


@kernel
def _tally(active, arrival_step):
    """Active robots, and active robots that have not arrived."""
    count, left = 0, 0
    for i in range(active.shape[0]):
        if active[i]:
            count += 1
            if arrival_step[i] < 0:
                left += 1
    return count, left


@kernel
def _still(pos, before, active, distance):
    """No active robot moved more than ``distance`` m between ``before`` and ``pos``."""
    for i in range(pos.shape[0]):
        if active[i] and not \
                np.hypot(pos[i, 0] - before[i, 0], pos[i, 1] - before[i, 1]) <= distance:
            return False
    return True
