"""Lidar: ``rays`` rays per robot, readings are distances from the robot's surface.

Ray ``j`` points at angle ``2πj / rays`` in the world frame (ray 0 along +x;
robots are holonomic circles, so no heading matters). A reading is the
distance in m from the robot's surface to the first shape the ray hits within
``range``, or ``inf`` for none (SPEC §1.2). A shape that lies between two rays
is missed: that is the paper's "low sensitivity of the lidar".

:class:`SegmentQueryLidar` casts each ray as one pymunk ``segment_query_first``
from the robot's centre, filtered by the robot's own group so that it never
hits its own shape. It is the reference every faster lidar must match.
"""

from __future__ import annotations

import numpy as np

from .scenario import Lidar as LidarSpec
from .world import World, robot_filter


def ray_angles(rays: int) -> np.ndarray:
    """(rays,) ray directions in rad, counter-clockwise from +x."""
    return 2 * np.pi * np.arange(rays) / rays


class SegmentQueryLidar:
    """One Python-level pymunk segment query per ray: simple, exact, the reference."""

    name = "segment"

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        self.spec = spec
        self.radius = radius
        self.angles = ray_angles(spec.rays)
        self.directions = np.stack([np.cos(self.angles), np.sin(self.angles)], axis=1)

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Exact readings (no noise) for robots ``idx`` at ``positions`` (len(idx), 2).

        Returns (len(idx), rays) distances in m, ``inf`` where nothing is in range.
        """
        r, reach = self.radius, self.radius + self.spec.range
        out = np.full((len(idx), self.spec.rays), np.inf)
        ends = positions[:, None, :] + reach * self.directions[None, :, :]
        query = world.space.segment_query_first
        for row, i in enumerate(idx):
            start = (float(positions[row, 0]), float(positions[row, 1]))
            filt = robot_filter(int(i))
            for j in range(self.spec.rays):
                hit = query(start, (float(ends[row, j, 0]), float(ends[row, j, 1])), 0.0, filt)
                if hit is not None:
                    out[row, j] = max(hit.alpha * reach - r, 0.0)
        return out


def add_noise(readings: np.ndarray, spec: LidarSpec, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise (σ = ``noise`` m) on hits, then ``dropout``; readings stay in [0, range].

    A noisy reading pushed beyond ``range`` reads as none. Draws from ``rng``
    only when noise or dropout is non-zero, so noiseless runs consume nothing.
    """
    out = readings
    if spec.noise > 0:
        hit = np.isfinite(out)
        noisy = out + rng.normal(0.0, spec.noise, size=out.shape)
        out = np.where(hit, np.maximum(noisy, 0.0), np.inf)
        out[out > spec.range] = np.inf
    if spec.dropout > 0:
        lost = rng.random(out.shape) < spec.dropout
        out = np.where(lost, np.inf, out)
    return out


LIDARS = {SegmentQueryLidar.name: SegmentQueryLidar}
"""Lidar implementations by name (``Simulation(lidar=...)``, ``swarmphys run --lidar``)."""
