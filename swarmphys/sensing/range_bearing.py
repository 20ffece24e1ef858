"""Range and bearing: each robot senses the other robots within a range (``robots.range_bearing``).

The swarm-robotics standard of ARGoS's ``range_and_bearing`` sensor and the e-puck's
range-and-bearing board: each active robot receives, from every other active robot
whose centre is within ``range`` of its own, the distance between the centres and
the direction to it, the nearest ``max_neighbours`` of them, nearest first (equal
distances: the lower id first). The bearing is measured in the world frame or from the
robot's heading (``frame``), in (−π, π]. Nothing occludes (the signal is not a ray:
ARGoS's line-of-sight check is not modelled) and there is no noise.

Observation fields, M the scanning robots and K = ``max_neighbours``:

- ``neighbour_range`` (M, K): distance between centres, m; ``inf`` past the count;
- ``neighbour_bearing`` (M, K): direction to the neighbour, rad; 0 past the count;
- ``neighbour_id`` (M, K): the neighbour's robot id; −1 past the count;
- ``neighbour_count`` (M,): how many were sensed (≤ K).

The scan is array-at-a-time over the swarm (numpy): the distances of all pairs, in
blocks of rows that bound its memory, so its cost grows as the scanning robots × the
active robots (docs/guide/extending.md).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from ..spec.fields import Float, Int
from ..spec.limits import MAX_LENGTH, MAX_ROBOTS
from ..spec.sensors import SensorParams, register_sensor
from .protocol import Canvas, Sensor, Swarm

BLOCK = 1 << 22
"""Most pair distances held at once (32 MiB of doubles per array)."""

LINK = (90, 140, 220)
"""Colour of a sensed neighbour's link in the viewer."""


class RangeBearingParams(SensorParams):
    range: Annotated[Float, Field(gt=0, le=MAX_LENGTH)] = 0.8
    """Largest distance between two robots' centres at which they sense each other, m
    (the e-puck board's is about 0.8 m)."""
    max_neighbours: Annotated[Int, Field(ge=1, le=MAX_ROBOTS)] = 8
    """Most neighbours a robot senses at once (the nearest)."""
    frame: Literal["world", "robot"] = "robot"
    """``robot``: bearings from the robot's heading (its body's angle), as on the
    robot; ``world``: from world +x."""


@register_sensor("range_bearing", RangeBearingParams)
class RangeBearing(Sensor):
    """The range and bearing of the nearest other robots within a range (ARGoS's
    ``range_and_bearing``, the e-puck's board): ``neighbour_range``,
    ``neighbour_bearing``, ``neighbour_id`` and ``neighbour_count``."""

    fields = ("neighbour_range", "neighbour_bearing", "neighbour_id", "neighbour_count")

    def __init__(self, params: RangeBearingParams, robots, scenario) -> None:
        super().__init__(params, robots, scenario)
        self.needs_headings = params.frame == "robot"

    def scan(self, swarm: Swarm, idx: np.ndarray) -> dict[str, np.ndarray]:
        p = self.params
        rng, bearing, ids, count = neighbours(swarm.positions, swarm.members, idx, p.range,
                                              p.max_neighbours)
        if p.frame == "robot":
            bearing = _wrap(bearing - swarm.headings[idx][:, None])
            bearing[ids < 0] = 0.0
        return {"neighbour_range": rng, "neighbour_bearing": bearing, "neighbour_id": ids,
                "neighbour_count": count}

    def draw(self, canvas: Canvas, swarm: Swarm, idx: np.ndarray) -> None:
        """A line from each robot to each neighbour it senses."""
        _, _, ids, _ = neighbours(swarm.positions, swarm.members, idx, self.params.range,
                                  self.params.max_neighbours)
        rows, cols = np.nonzero(ids >= 0)
        if len(rows):
            canvas.lines(swarm.positions[idx[rows]], swarm.positions[ids[rows, cols]], LINK)


def neighbours(positions: np.ndarray, members: np.ndarray, idx: np.ndarray, reach: float,
               most: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(range, world bearing, id, count) of the nearest ≤ ``most`` robots of ``members``
    within ``reach`` m (centre to centre) of each robot of ``idx``, itself left out:
    (M, most) each but the count (M,), padded with inf, 0 and −1."""
    m = len(idx)
    out_range = np.full((m, most), np.inf)
    out_bearing = np.zeros((m, most))
    out_id = np.full((m, most), -1, dtype=np.int64)
    count = np.zeros(m, dtype=np.int64)
    members = np.asarray(members, dtype=np.int64)
    if m == 0 or len(members) == 0:
        return out_range, out_bearing, out_id, count
    emit = positions[members]
    rows_per_block = max(1, BLOCK // len(members))
    for lo in range(0, m, rows_per_block):
        hi = min(m, lo + rows_per_block)
        me = positions[idx[lo:hi]]
        dx = emit[None, :, 0] - me[:, None, 0]
        dy = emit[None, :, 1] - me[:, None, 1]
        d = np.hypot(dx, dy)
        near = (d <= reach) & (members[None, :] != idx[lo:hi, None])
        r, c = np.nonzero(near)            # row-major: each row's ids ascending
        dist = d[r, c]
        order = np.lexsort((members[c], dist, r))   # by row, distance, id
        r, c, dist = r[order], c[order], dist[order]
        start = np.searchsorted(r, np.arange(hi - lo))
        rank = np.arange(len(r)) - start[r]
        keep = rank < most
        r, c, dist, rank = r[keep], c[keep], dist[keep], rank[keep]
        out_range[lo + r, rank] = dist
        out_bearing[lo + r, rank] = np.arctan2(dy[r, c], dx[r, c])
        out_id[lo + r, rank] = members[c]
        count[lo:hi] = np.bincount(r, minlength=hi - lo)
    return out_range, out_bearing, out_id, count


def _wrap(a: np.ndarray) -> np.ndarray:
    """Angles into (−π, π] (as :mod:`swarmphys.core.physics.drive` wraps a heading error)."""
    return math.pi - (math.pi - a) % (2.0 * math.pi)
