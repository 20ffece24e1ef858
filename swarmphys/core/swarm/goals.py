"""Each robot's goal: its group's target centre, or the next of its group's waypoints.

A group with ``waypoints: [w0, …, wL]`` sends each of its robots to w0, then
w1, and so on: a robot moves on to the next waypoint once its centre is within
the target radius of the current one (several in one step when they are that
close together), and arrives (SPEC §1.7, ``on_arrival``) when its centre is
within the target radius of wL while wL is its goal. Robots keep their own
place in the list, so each visits every waypoint in order.
"""

from __future__ import annotations

import numpy as np

from ...jit import kernel
from ...spec.scenario import Scenario
from .groups import Groups
from .status import ACTIVE


class Goals:
    """Per-robot goals of one run.

    Attributes:
        waypoints: each group's (L, 2) waypoints, m, or None (the target centre).
        index: (N,) each robot's current waypoint (0 for groups without).
        current: (N, 2) each robot's current goal, m.
        final: each group's last goal (2,), m: its last waypoint or its target centre.
    """

    def __init__(self, scenario: Scenario, groups: Groups) -> None:
        self.groups = groups
        self.waypoints = [None if g.waypoints is None else np.asarray(g.waypoints, dtype=float)
                          for g in scenario.groups]
        self.final = [np.asarray(t.center, dtype=float) if w is None else w[-1].copy()
                      for w, t in zip(self.waypoints, groups.targets)]
        self.index = np.zeros(groups.count, dtype=np.int64)
        self.current = np.empty((groups.count, 2))
        for k in range(len(groups)):
            ids = groups.ids(k)
            w = self.waypoints[k]
            self.current[ids.start:ids.stop] = self.final[k] if w is None else w[0]

    def restart(self, i: int) -> None:
        """Robot ``i`` starts its group's waypoints again (a revived robot)."""
        k = int(self.groups.of[i])
        self.index[i] = 0
        w = self.waypoints[k]
        self.current[i] = self.final[k] if w is None else w[0]

    def arrivals(self, k: int, positions: np.ndarray, status: np.ndarray,
                 arrival_step: np.ndarray) -> np.ndarray:
        """Robots of group ``k`` that arrive now (ids, ascending), after moving on past
        the waypoints they have reached."""
        ids = self.groups.ids(k)
        radius = self.groups.targets[k].radius
        w = self.waypoints[k]
        if w is None:
            w = self.final[k][None, :]
        return _advance(positions, w, self.index, self.current, radius, status, arrival_step,
                        ids.start, ids.stop)


@kernel
def _advance(pos, waypoints, index, current, radius, status, arrival_step, lo, hi):
    """For the active, not yet arrived robots lo..hi-1: move on past every waypoint
    within ``radius`` (updating ``index`` and ``current`` in place); those within
    ``radius`` of the last one arrive. Removed robots (NaN) reach nothing."""
    out = []
    last = waypoints.shape[0] - 1
    for i in range(lo, hi):
        if status[i] != ACTIVE or arrival_step[i] >= 0:
            continue
        while True:
            w = index[i]
            d = np.hypot(pos[i, 0] - waypoints[w, 0], pos[i, 1] - waypoints[w, 1])
            if not d <= radius:
                break
            if w == last:
                out.append(i)
                break
            index[i] = w + 1
            current[i, 0], current[i, 1] = waypoints[w + 1, 0], waypoints[w + 1, 1]
    return np.array(out, dtype=np.int64)
