"""Observations built by hand for the behavior and controller tests: 12 rays 30° apart,
ray j at 30·j degrees."""

from __future__ import annotations

import numpy as np

from swarmphys import Observations
from swarmphys.spec.scenario import Lidar

RAYS = 12
INF = np.inf


def obs(readings=None, *, positions=None, leader=(0.0, 0.0), target=(0.0, 1.0),
        has_leader=True, ref_distance=None) -> Observations:
    """Observations for len(readings) robots; by default the goal direction is +y."""
    readings = np.atleast_2d(np.asarray(readings if readings is not None
                                        else [INF] * RAYS, dtype=float))
    n = len(readings)
    positions = np.zeros((n, 2)) if positions is None else np.asarray(positions, float)
    return Observations(
        positions=positions, velocities=np.zeros((n, 2)), readings=readings,
        ray_angles=Lidar(rays=readings.shape[1]).ray_angles(),
        leader=np.broadcast_to(np.asarray(leader, float), (n, 2)).copy(),
        has_leader=np.full(n, has_leader), target=np.asarray(target, float),
        ref_distance=np.zeros(n) if ref_distance is None else np.asarray(ref_distance, float))


def ring(**hits: float) -> list[float]:
    """12 readings, inf except ``r<j>=d``."""
    out = [INF] * RAYS
    for k, d in hits.items():
        out[int(k[1:])] = d
    return out
