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

``leader.over`` (a reading of the paper; virtual leader, everyone hears everyone)
says which robots eq. (3) averages: the active ones, all but the arrived ones, or
all (:func:`leader_members`; docs/reference/model.md, "Readings of the paper").
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import kernel
from ...spec.scenario import RobotLeader, Scenario, VirtualLeader
from .groups import Groups
from .status import ACTIVE

OVER = {"active": 0, "unarrived": 1, "all": 2}
"""``leader.over`` → the code :func:`leader_members` takes."""


class LeaderEstimator:
    """Per-robot leader estimates.

    rng: the communication generator; needed only when messages can be lost.
    groups: the robots' groups; with ``leader: {type: virtual, scope: group}`` and
    more than one group, each robot's leader is eq. (3) over its own group (and it
    hears only its own group's messages).
    """

    def __init__(self, scenario: Scenario, rng: np.random.Generator | None = None,
                 groups: Groups | None = None) -> None:
        self.spec = scenario.leader
        self.comm = scenario.communication
        self.rng = rng
        self.groups = groups
        self.per_group = (groups is not None and len(groups) > 1
                          and isinstance(self.spec, VirtualLeader) and self.spec.scope == "group")
        """Each group has its own virtual leader."""
        self.over = getattr(self.spec, "over", "active")
        """Which robots eq. (3) averages (``leader.over``)."""
        self.arrived_at: dict[int, tuple[float, float]] = {}
        """Robot → where it arrived, for robots an arrival removed from the world
        (``leader.over: all`` counts them there)."""

    def arrived(self, i: int, position) -> None:
        """Robot ``i`` arrived at ``position`` (before an arrival removes it)."""
        if self.over == "all":
            self.arrived_at[int(i)] = (float(position[0]), float(position[1]))

    def members(self, positions: np.ndarray, status: np.ndarray, arrival_step: np.ndarray,
                in_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The positions and the mask that eq. (3) averages under ``leader.over``, for
        :meth:`estimate_all` (``active``: ``positions`` and the active robots)."""
        code = OVER[self.over]
        if code == 0:
            return positions, status == ACTIVE
        removed = np.full((len(positions), 2), np.nan)
        for i, p in self.arrived_at.items():
            if i < len(removed) and not in_world[i] and arrival_step[i] >= 0:
                removed[i] = p
        return leader_members(positions, status, arrival_step, in_world, removed, code)

    @property
    def everyone_hears_everyone(self) -> bool:
        return self.comm.range is None and self.comm.loss == 0

    def estimate_all(self, positions: np.ndarray, active: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Each robot's leader estimate and has-leader flag, and the global leader.

        positions: (N, 2) centres, m (rows of inactive robots are ignored).
        active: (N,) bool.
        Returns ((N, 2) leader positions, (N,) bool, the global leader
        (:meth:`global_leader`) or None); rows of inactive robots are zero /
        False when communication is restricted. With a leader per group the global
        leader is that of the whole swarm, and each robot's is its group's.
        """
        point = self.global_leader(positions, active)
        n = len(positions)
        if self.per_group:
            est, has = np.zeros((n, 2)), np.zeros(n, dtype=bool)
            for k in range(len(self.groups)):
                ids = self.groups.ids(k)
                sl = slice(ids.start, ids.stop)
                if self.everyone_hears_everyone:
                    x, y, count = _active_mean(positions[sl], active[sl])
                    if count:
                        est[sl] = (x, y)
                        has[sl] = True
                else:
                    est[sl], has[sl] = self._heard_estimates(positions[sl], active[sl])
            return est, has, point
        if self.everyone_hears_everyone:
            if point is None:
                return np.zeros((n, 2)), np.zeros(n, dtype=bool), None
            est = np.empty((n, 2))
            est[:] = point
            return est, np.ones(n, dtype=bool), point
        return (*self._heard_estimates(positions, active), point)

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

    def group_truth(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray:
        """(N, 2) each robot's group leader as everyone-hears-everyone would give it
        (eq. 3 over the group's active robots; NaN for a group with none)."""
        out = np.full((len(positions), 2), np.nan)
        for k in range(len(self.groups)):
            ids = self.groups.ids(k)
            x, y, count = _active_mean(positions[ids.start:ids.stop],
                                       active[ids.start:ids.stop])
            if count:
                out[ids.start:ids.stop] = (x, y)
        return out

    def global_leader(self, positions: np.ndarray, active: np.ndarray) -> np.ndarray | None:
        """The swarm's leader position (2,), or None when there is none."""
        if isinstance(self.spec, RobotLeader):
            k = self.spec.id
            return positions[k].copy() if active[k] else None
        x, y, count = _active_mean(positions, active)
        return np.array([x, y]) if count else None


@kernel
def leader_members(positions, status, arrival_step, in_world, removed, over):
    """(positions, mask) of the robots eq. (3) averages: ``over`` 0 the active robots;
    1 the robots in the world that have not arrived (active, crashed, failed); 2 every
    robot in the world and every arrival removed from it, at its arrival position
    (``removed``: (N, 2), NaN but for those). A robot that vanished counts in none."""
    n = positions.shape[0]
    pos = positions.copy()
    mask = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        if over == 0:
            mask[i] = status[i] == ACTIVE
        elif over == 1:
            mask[i] = in_world[i] and arrival_step[i] < 0
        elif in_world[i]:
            mask[i] = True
        elif math.isfinite(removed[i, 0]):
            pos[i, 0], pos[i, 1] = removed[i, 0], removed[i, 1]
            mask[i] = True
    return pos, mask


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
