"""The leader every robot steers by (SPEC §1.1), as each robot knows it.

``virtual``: the mean position of the active robots, eq. (3).
``robot``: robot K's position while K is active; once K is gone the swarm has
no leader and ``move_to_goal`` gives zero (the paper's argument for a
virtual leader, made measurable).

Communication (``communication: {range: R, loss: p}``): the robots broadcast
their positions; robot i hears robot j when their centres are at most R
apart (any distance when R is none), and each message (one per ordered pair
and step) is lost with probability p, drawn from the run's communication
generator. With a virtual leader, robot i's estimate is eq. (3) over what it
hears: the mean of its own position and the positions it received. With a
physical leader K, robot i has a leader only when it is K or hears K.
``range: null, loss: 0`` is everyone hears everyone: the global leader,
computed exactly as without communication.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .scenario import RobotLeader, Scenario


class LeaderEstimator:
    """Per-robot leader estimates.

    rng: the communication generator; needed only when messages can be lost.
    """

    def __init__(self, scenario: Scenario, rng: np.random.Generator | None = None) -> None:
        self.spec = scenario.leader
        self.comm = scenario.communication
        self.rng = rng
        self.spread = LeaderSpread()

    @property
    def everyone_hears_everyone(self) -> bool:
        return self.comm.range is None and self.comm.loss == 0

    def estimate(self, positions: np.ndarray, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Leader position and has-leader flag for each of the N robots.

        positions: (N, 2) centres, m (rows of inactive robots are ignored).
        active: (N,) bool.
        Returns ((N, 2) leader positions, (N,) bool); rows of inactive robots
        are zero / False when communication is restricted.
        """
        est, has, _ = self.estimate_all(positions, active)
        return est, has

    def estimate_all(self, positions: np.ndarray, active: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """:meth:`estimate` plus the global leader (:meth:`global_leader`), computed once."""
        point = self.global_leader(positions, active)
        n = len(positions)
        if self.everyone_hears_everyone:
            if point is None:
                return np.zeros((n, 2)), np.zeros(n, dtype=bool), None
            est = np.empty((n, 2))
            est[:] = point
            return est, np.ones(n, dtype=bool), point
        return (*self._heard_estimates(positions, active), point)

    def record_spread(self, estimates: np.ndarray, has: np.ndarray,
                      point: np.ndarray | None) -> None:
        """:meth:`LeaderSpread.update` with this step's estimates of the active robots;
        without restrictions every estimate *is* the global leader, and nothing is compared."""
        if self.everyone_hears_everyone:
            self.spread.update_exact(len(has), point)
        else:
            self.spread.update(estimates, has, point)

    def _heard_estimates(self, positions: np.ndarray, active: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's eq. (3) over the positions it hears this step (SPEC §2 communication)."""
        n = len(positions)
        est, has = np.zeros((n, 2)), np.zeros(n, dtype=bool)
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            return est, has
        p = positions[idx]
        rx, tx = self.heard(p)
        if isinstance(self.spec, RobotLeader):
            k = self.spec.id
            if not active[k]:
                return est, has
            kk = int(np.searchsorted(idx, k))
            got = np.zeros(len(idx), dtype=bool)
            got[kk] = True
            got[rx[tx == kk]] = True
            est[idx[got]] = positions[k]
            has[idx[got]] = True
            return est, has
        m = len(idx)
        counts = 1.0 + np.bincount(rx, minlength=m)
        sx = p[:, 0] + np.bincount(rx, weights=p[tx, 0], minlength=m)
        sy = p[:, 1] + np.bincount(rx, weights=p[tx, 1], minlength=m)
        est[idx] = np.stack([sx / counts, sy / counts], axis=1)
        has[idx] = True
        return est, has

    def heard(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Messages received this step among robots at ``p`` (M, 2): (receiver, sender)
        index arrays into ``p``, sorted, self excluded."""
        m = len(p)
        if self.comm.range is None:
            rx, tx = np.nonzero(~np.eye(m, dtype=bool))
        else:
            from scipy.spatial import cKDTree

            pairs = cKDTree(p).query_pairs(self.comm.range, output_type="ndarray")
            rx = np.concatenate([pairs[:, 0], pairs[:, 1]])
            tx = np.concatenate([pairs[:, 1], pairs[:, 0]])
            order = np.lexsort((tx, rx))  # independent of the k-d tree's traversal
            rx, tx = rx[order], tx[order]
        if self.comm.loss > 0 and len(rx):
            kept = self.rng.random(len(rx)) >= self.comm.loss
            rx, tx = rx[kept], tx[kept]
        return rx, tx

    def global_leader(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray | None:
        """The swarm's leader position (2,), or None when there is none."""
        if isinstance(self.spec, RobotLeader):
            k = self.spec.id
            return positions[k].copy() if active[k] else None
        x, y, count = _active_mean(positions, active)
        return np.array([x, y]) if count else None


@kernel
def _active_mean(positions, active):
    """Mean position of the active rows and their count: eq. (3), summed row by row
    as ``positions[active].mean(axis=0)`` sums them, so the same bits."""
    sx = sy = 0.0
    count = 0
    for i in range(positions.shape[0]):
        if active[i]:
            if count == 0:
                sx, sy = positions[i, 0], positions[i, 1]
            else:
                sx += positions[i, 0]
                sy += positions[i, 1]
            count += 1
    if count == 0:
        return 0.0, 0.0, 0
    return sx / count, sy / count, count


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
        """estimates: (M, 2) of the M active robots; has: (M,) bool; point: global leader."""
        self._robot_steps += len(has)
        self._without += float(np.sum(~has))
        if point is None or not np.any(has):
            return
        d = float(np.max(np.hypot(*(estimates[has] - point).T)))
        self.steps += 1
        self._sum += d
        self.max = max(self.max, d)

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
