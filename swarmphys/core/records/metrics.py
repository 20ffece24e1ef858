"""Run-wide measurements the report needs, updated once per step from outside
the physics: the closest two robots ever came, the robots' mean speed, and how
far their leader estimates strayed (:class:`LeaderSpread`)."""

from __future__ import annotations

import math

import numpy as np

from ...jit import kernel

PAIRWISE_MAX = 500
"""Up to this many robots, all pairs are compared; above, pairs in neighbouring grid cells."""


def min_gap(positions: np.ndarray, radius: float, present: np.ndarray | None = None) -> float:
    """Smallest surface-to-surface distance between any two robots, m (negative = overlap).

    positions: (N, 2) robot centres; present: (N,) bool, the rows to compare
    (default all; rows left out may be NaN). inf when fewer than two are compared.
    """
    if present is None:
        present = np.ones(len(positions), dtype=bool)
    if len(positions) <= PAIRWISE_MAX:
        d2 = _min_dist2(np.ascontiguousarray(positions, dtype=float), present)
        return math.sqrt(d2) - 2 * radius if d2 < np.inf else float("inf")
    p = np.ascontiguousarray(positions[present], dtype=float)
    if len(p) < 2:
        return float("inf")
    cell = 4 * radius
    best = _min_dist2_near(p, cell)
    if best < cell * cell:
        return math.sqrt(best) - 2 * radius
    from scipy.spatial import cKDTree  # a sparse swarm: no two robots within a cell

    dist, _ = cKDTree(p).query(p, k=2)
    return float(dist[:, 1].min()) - 2 * radius


def min_gap_radii(positions: np.ndarray, radii: np.ndarray, present: np.ndarray) -> float:
    """:func:`min_gap` for robots of several radii (N,), m: min over pairs of
    |c_i − c_j| − r_i − r_j."""
    if len(positions) <= PAIRWISE_MAX:
        return _min_gap_pairs(np.ascontiguousarray(positions, dtype=float), radii, present)
    keep = np.flatnonzero(present)
    if len(keep) < 2:
        return float("inf")
    p, r = positions[keep], radii[keep]
    from scipy.spatial import cKDTree

    tree = cKDTree(p)
    nearest = float(tree.query(p, k=2)[0][:, 1].min())
    # the closest pair by gap has centres at most nearest + 2 (r_max − r_min) apart
    reach = nearest + 2 * float(r.max() - r.min())
    pairs = tree.query_pairs(reach * (1 + 1e-9), output_type="ndarray")
    d = np.hypot(*(p[pairs[:, 0]] - p[pairs[:, 1]]).T)
    return float(np.min(d - r[pairs[:, 0]] - r[pairs[:, 1]]))


@kernel
def _min_gap_pairs(p, radii, present):
    """Smallest surface gap over all pairs of present rows, m (inf: fewer than two)."""
    best = np.inf
    for i in range(p.shape[0]):
        if present[i]:
            for j in range(i + 1, p.shape[0]):
                if present[j]:
                    dx, dy = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
                    best = min(best, np.hypot(dx, dy) - radii[i] - radii[j])
    return best


@kernel
def _min_dist2(p, present):
    """Smallest squared centre distance over all pairs of present rows, m²."""
    best = np.inf
    for i in range(p.shape[0]):
        if present[i]:
            for j in range(i + 1, p.shape[0]):
                if present[j]:
                    dx, dy = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
                    best = min(best, dx * dx + dy * dy)
    return best


@kernel
def _min_dist2_near(p, cell):
    """:func:`_min_dist2` over the pairs in the same or adjacent square cells of side
    ``cell``: exact whenever the closest pair is less than ``cell`` apart. inf when
    the swarm is so sparse that the grid would have more than 16 cells per robot."""
    n = p.shape[0]
    x0, y0 = p[:, 0].min(), p[:, 1].min()
    nx = int((p[:, 0].max() - x0) / cell) + 1
    ny = int((p[:, 1].max() - y0) / cell) + 1
    if nx * ny > 16 * n:
        return np.inf
    ix = ((p[:, 0] - x0) / cell).astype(np.int64)
    iy = ((p[:, 1] - y0) / cell).astype(np.int64)
    key = ix * ny + iy
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    for i in range(n):
        start[key[i] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for i in range(n):
        members[fill[key[i]]] = i
        fill[key[i]] += 1
    best = np.inf
    for i in range(n):
        for cx in range(max(ix[i] - 1, 0), min(ix[i] + 2, nx)):
            for cy in range(max(iy[i] - 1, 0), min(iy[i] + 2, ny)):
                c = cx * ny + cy
                for s in range(start[c], start[c + 1]):
                    j = members[s]
                    if j > i:
                        ex, ey = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1]
                        best = min(best, ex * ex + ey * ey)
    return best


@kernel
def _speeds(velocities, active):
    """|v| of the active robots, in robot order, m/s."""
    out = np.empty(np.count_nonzero(active))
    k = 0
    for i in range(velocities.shape[0]):
        if active[i]:
            out[k] = np.hypot(velocities[i, 0], velocities[i, 1])
            k += 1
    return out


class Metrics:
    """Accumulates the minimum robot–robot gap and the mean speed of active robots."""

    def __init__(self, radius: float, radii: np.ndarray | None = None) -> None:
        """radius: m, every robot's; radii: (N,) each robot's, m, when they differ."""
        self.radius = radius
        self.radii = radii
        self.min_separation = float("inf")
        self._speed_sum = 0.0
        self._speed_count = 0
        self.leader_spread = LeaderSpread()

    def update(self, positions: np.ndarray, in_world: np.ndarray, velocities: np.ndarray,
               active: np.ndarray) -> None:
        """positions, velocities: (N, 2); in_world, active: (N,) bool."""
        speeds = _speeds(velocities, active)
        gap = min_gap(positions, self.radius, in_world) if self.radii is None else \
            min_gap_radii(positions, self.radii, in_world)
        # numpy's pairwise sum: the report's bits
        self.add_step(gap, float(speeds.sum()), len(speeds))

    def add_step(self, gap: float, speed_sum: float, count: int) -> None:
        """One step's minimum gap (m), and the sum of the speeds (m/s) of its ``count``
        active robots."""
        self.min_separation = min(self.min_separation, gap)
        self._speed_sum += speed_sum
        self._speed_count += count

    @property
    def mean_speed(self) -> float:
        """Mean |v| over every active robot at every step, m/s (0 before any step)."""
        return self._speed_sum / self._speed_count if self._speed_count else 0.0


class LeaderSpread:
    """How far the robots' leader estimates stray from the global leader.

    Each step: the largest distance, m, between any active robot's estimate
    (robots that have one) and the global leader (eq. 3 over all active
    robots, or the physical leader's position); and the fraction of active
    robots without a leader. ``mean``/``max`` are over the steps that had a
    global leader. Exactly 0 when everyone hears everyone.
    """

    def __init__(self) -> None:
        self.steps = 0
        self._sum = 0.0
        self.max = 0.0
        self._without = 0.0
        self._robot_steps = 0

    def update(self, estimates: np.ndarray, has: np.ndarray, point: np.ndarray | None) -> None:
        """estimates: (M, 2) of the M active robots; has: (M,) bool; point: global leader
        (2,), or (M, 2) each robot's own (its group's, with a leader per group)."""
        self._robot_steps += len(has)
        self._without += float(np.sum(~has))
        if point is None or not np.any(has):
            return
        d = float(np.max(np.hypot(*(estimates[has] - (point[has] if point.ndim == 2
                                                          else point)).T)))
        self.steps += 1
        self._sum += d
        self.max = max(self.max, d)

    def record(self, estimates: np.ndarray, has: np.ndarray, point: np.ndarray | None,
               exact: bool) -> None:
        """This step's estimates of the active robots; ``exact``: everyone hears everyone,
        so every estimate *is* the global leader and nothing is compared."""
        if exact:
            self.update_exact(len(has), point)
        else:
            self.update(estimates, has, point)

    def update_exact(self, active: int, point: np.ndarray | None) -> None:
        """:meth:`update` for ``active`` robots whose estimates all equal ``point``."""
        self._robot_steps += active
        if point is None:
            self._without += float(active)
        elif active:
            self.steps += 1
            self.max = max(self.max, 0.0)

    @property
    def mean(self) -> float:
        return self._sum / self.steps if self.steps else 0.0

    def as_dict(self) -> dict[str, float]:
        return {"mean": self.mean, "max": self.max,
                "without_leader": self._without / self._robot_steps if self._robot_steps
                else 0.0}
