"""Starting positions of the robots, from a scenario's ``robots.formation``."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ScenarioError
from ..spec.scenario import (
    CircleFormation,
    ExplicitFormation,
    GridFormation,
    LineFormation,
    RandomFormation,
    Robots,
)

KEY = "robots.formation"


def formation_positions(robots: Robots, rng: np.random.Generator,
                        key: str = KEY) -> np.ndarray:
    """(count, 2) robot centres in m, id order. ``rng`` draws ``random`` positions and
    ``jitter`` offsets; a formation with neither draws nothing. ``key`` names the
    formation in errors."""
    pos = _nominal(robots, rng, key)
    jitter = getattr(robots.formation, "jitter", 0.0)
    if jitter > 0:
        pos = pos + rng.uniform(-jitter, jitter, size=pos.shape)
    return pos


def _nominal(robots: Robots, rng: np.random.Generator, key: str) -> np.ndarray:
    f, n = robots.formation, robots.count
    if isinstance(f, GridFormation):
        cols = math.ceil(math.sqrt(n))
        rows = math.ceil(n / cols)
        i = np.arange(n)
        row, col = i // cols, i % cols
        x = f.center[0] + (col - (cols - 1) / 2) * f.spacing
        y = f.center[1] + ((rows - 1) / 2 - row) * f.spacing
        return np.stack([x, y], axis=1).astype(float)
    if isinstance(f, LineFormation):
        t = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
        a, b = np.asarray(f.start, float), np.asarray(f.end, float)
        return a[None, :] + t[:, None] * (b - a)[None, :]
    if isinstance(f, CircleFormation):
        th = 2 * np.pi * np.arange(n) / n
        return np.stack([f.center[0] + f.radius * np.cos(th),
                         f.center[1] + f.radius * np.sin(th)], axis=1)
    if isinstance(f, ExplicitFormation):
        return np.asarray(f.positions, dtype=float).reshape(n, 2)
    if isinstance(f, RandomFormation):
        return _random(robots, f, rng, key)
    raise TypeError(f"unhandled formation {type(f).__name__}")


def _random(robots: Robots, f: RandomFormation, rng: np.random.Generator,
            key: str) -> np.ndarray:
    """Rejection sampling: centres at least ``2 r + min_separation`` apart."""
    (x0, y0), (x1, y1) = f.region
    need = 2 * robots.radius + f.min_separation
    n = robots.count
    out = np.empty((n, 2))
    placed = 0
    tries = 0
    budget = 2000 * n
    while placed < n:
        if tries >= budget:
            raise ScenarioError(
                f"could not place {n} robots {need:g} m apart (centre to centre) in region "
                f"{[list(p) for p in f.region]} after {budget} tries; enlarge the region or "
                f"lower count / min_separation", key=key)
        batch = rng.uniform((x0, y0), (x1, y1), size=(min(4 * n, 4096), 2))
        for p in batch:
            tries += 1
            if placed:
                d = out[:placed] - p
                if np.min(d[:, 0] ** 2 + d[:, 1] ** 2) < need * need:
                    continue
            out[placed] = p
            placed += 1
            if placed == n:
                break
    return out


_ALL_PAIRS_UP_TO = 300
"""Up to this many robots, all pairs are checked with numpy first (no scipy import,
~0.3 s of a small run's start); cKDTree decides, and names the pair, only when some
pair is within 1e-9 of the limit or closer."""


def check_separation(positions: np.ndarray, radius: float | np.ndarray,
                     key: str = KEY) -> None:
    """Refuse formations whose robots overlap (centres closer than the sum of their
    radii). radius: m, one for all robots or (N,) one each (groups)."""
    n = len(positions)
    if n < 2:
        return
    if not np.isscalar(radius):
        _check_separation_radii(positions, np.asarray(radius, dtype=float), key)
        return
    limit = 2 * radius * (1 - 1e-9)
    if n <= _ALL_PAIRS_UP_TO:
        d = positions[:, None, :] - positions[None, :, :]
        d2 = d[..., 0] ** 2 + d[..., 1] ** 2
        d2[np.diag_indices(n)] = np.inf
        if not (d2 <= limit * limit * (1 + 1e-9)).any():
            return       # no pair near the limit: cKDTree would find none either
    from scipy.spatial import cKDTree

    pairs = cKDTree(positions).query_pairs(limit, output_type="ndarray")
    if len(pairs):
        i, j = sorted(pairs[0])
        gap = float(np.hypot(*(positions[i] - positions[j])))
        raise ScenarioError(
            f"robots {i} and {j} overlap at the start: centres {gap:.4g} m apart, need at "
            f"least 2 × radius = {2 * radius:g} m ({len(pairs)} overlapping pair(s)); "
            f"increase the spacing or lower the radius", key=key)


def _check_separation_radii(positions: np.ndarray, radii: np.ndarray, key: str) -> None:
    """:func:`check_separation` for robots of several radii: the candidate pairs within
    twice the largest radius, then each against the sum of its own two."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(positions).query_pairs(2 * float(radii.max()) * (1 - 1e-9),
                                           output_type="ndarray")
    if not len(pairs):
        return
    pairs = np.sort(pairs, axis=1)
    d = np.hypot(*(positions[pairs[:, 0]] - positions[pairs[:, 1]]).T)
    need = radii[pairs[:, 0]] + radii[pairs[:, 1]]
    bad = np.flatnonzero(d < need * (1 - 1e-9))
    if len(bad):
        first = bad[np.lexsort((pairs[bad, 1], pairs[bad, 0]))[0]]
        i, j = pairs[first]
        raise ScenarioError(
            f"robots {i} and {j} overlap at the start: centres {d[first]:.4g} m apart, need "
            f"at least their radii's sum {need[first]:g} m ({len(bad)} overlapping pair(s)); "
            f"move the groups' formations apart or lower a radius", key=key)
