"""The leader every robot steers by (SPEC §1.1).

``virtual``: the mean position of the active robots, eq. (3).
``robot``: robot K's position while K is active; once K is gone the swarm has
no leader and ``move_to_goal`` gives zero (the paper's argument for a
virtual leader, made measurable).
"""

from __future__ import annotations

import numpy as np

from .scenario import RobotLeader, Scenario


class LeaderEstimator:
    """Per-robot leader estimates; every robot sees the same global leader."""

    def __init__(self, scenario: Scenario) -> None:
        self.spec = scenario.leader

    def estimate(self, positions: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Leader position and has-leader flag for each of the N robots.

        positions: (N, 2) centres, m (rows of inactive robots are ignored).
        active: (N,) bool.
        Returns ((N, 2) leader positions, (N,) bool).
        """
        n = len(positions)
        point = self.global_leader(positions, active)
        if point is None:
            return np.zeros((n, 2)), np.zeros(n, dtype=bool)
        return np.broadcast_to(point, (n, 2)).copy(), np.ones(n, dtype=bool)

    def global_leader(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray | None:
        """The swarm's leader position (2,), or None when there is none."""
        if isinstance(self.spec, RobotLeader):
            k = self.spec.id
            return positions[k].copy() if active[k] else None
        if not np.any(active):
            return None
        return positions[active].mean(axis=0)
