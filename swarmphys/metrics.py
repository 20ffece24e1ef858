"""Run-wide measurements the report needs, updated once per step from outside
the physics: the closest two robots ever came, and the robots' mean speed."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_PAIRWISE_MAX = 96
"""Up to this many robots, all pairs are compared directly; above, a k-d tree."""


def min_gap(positions: np.ndarray, radius: float) -> float:
    """Smallest surface-to-surface distance between any two robots, m (negative = overlap).

    positions: (N, 2) centres of the robots in the world (no NaN rows). inf when N < 2.
    """
    n = len(positions)
    if n < 2:
        return float("inf")
    if n <= _PAIRWISE_MAX:
        return math.sqrt(_min_dist2(np.ascontiguousarray(positions, dtype=float))) - 2 * radius
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(positions).query(positions, k=2)
    return float(dist[:, 1].min()) - 2 * radius


@njit(cache=True)
def _min_dist2(p):
    """Smallest squared centre distance over all pairs, m²."""
    best = np.inf
    for i in range(p.shape[0]):
        for j in range(i + 1, p.shape[0]):
            dx, dy = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
            best = min(best, dx * dx + dy * dy)
    return best


class Metrics:
    """Accumulates the minimum robot–robot gap and the mean speed of active robots."""

    def __init__(self, radius: float) -> None:
        self.radius = radius
        self.min_separation = float("inf")
        self._speed_sum = 0.0
        self._speed_count = 0

    def update(self, positions: np.ndarray, in_world: np.ndarray, velocities: np.ndarray,
               active: np.ndarray) -> None:
        """positions, velocities: (N, 2); in_world, active: (N,) bool."""
        self.min_separation = min(self.min_separation, min_gap(positions[in_world], self.radius))
        v = velocities[active]
        self._speed_sum += float(np.hypot(v[:, 0], v[:, 1]).sum())
        self._speed_count += len(v)

    @property
    def mean_speed(self) -> float:
        """Mean |v| over every active robot at every step, m/s (0 before any step)."""
        return self._speed_sum / self._speed_count if self._speed_count else 0.0
