"""A run's random generators: one ``SeedSequence(seed)``, one child per purpose.

Children are addressed by their fixed index, so adding a purpose never moves
the others: turning on lidar noise does not move the starting positions, and
old seeds keep giving the same runs.
"""

from __future__ import annotations

import numpy as np

STREAMS = ("formation", "sensors", "faults", "communication", "soak_laps", "obstacles")
"""Purposes, in the order of their child index."""


def generator(seed: int, stream: str) -> np.random.Generator:
    """The generator of ``stream`` for a run seeded ``seed``
    (equal to ``SeedSequence(seed).spawn(k + 1)[k]`` for k the stream's index)."""
    child = np.random.SeedSequence(seed, spawn_key=(STREAMS.index(stream),))
    return np.random.default_rng(child)
