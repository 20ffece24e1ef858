"""Starting positions of the robots, from a scenario's ``robots.formation``."""

from __future__ import annotations

import math

import numpy as np

from ...errors import ScenarioError
from ...spec.scenario import (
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
    """Rejection sampling: centres at least ``2 r + min_separation`` apart, drawn in
    batches, each draw kept unless it lies closer than that to one kept before it.

    The test against the robots of earlier batches is a lookup in a
    :class:`_CellGrid` (a spatial hash), and the test within a batch runs over the
    close pairs only, so a draw is kept or dropped exactly as by the all-pairs test
    (same arithmetic, same order): same draws, same positions. A count that no
    arrangement can fit is refused before any draw (:func:`max_fit`)."""
    (x0, y0), (x1, y1) = f.region
    need = 2 * robots.radius + f.min_separation
    n = robots.count
    most = max_fit(x1 - x0, y1 - y0, need)
    if n > most:
        raise ScenarioError(
            f"could not place {n} robots {need:g} m apart (centre to centre) in region "
            f"{[list(p) for p in f.region]}: at most {most} fit in any arrangement "
            f"(Oler's packing bound); enlarge the region or lower count / min_separation",
            key=key)
    out = np.empty((n, 2))
    grid = _CellGrid((x0, y0), (x1, y1), need)
    need2 = need * need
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
        keep = ~grid.any_closer(batch, out[:placed], need2)
        keep[keep] = _first_come(batch[keep], need, need2)
        kept = np.flatnonzero(keep)
        if placed + len(kept) >= n:
            kept = kept[:n - placed]
            tries += int(kept[-1]) + 1
        else:
            tries += len(batch)
        out[placed:placed + len(kept)] = batch[kept]
        grid.add(batch[kept], placed)
        placed += len(kept)
        if len(kept) * 10 < len(batch):   # crowded: most draws now fall in dead space
            grid.cover(out[:placed])
    return out


PACKING_SLACK = 1e-6
""":func:`max_fit` measures with a distance this much (relative) shorter than the
one asked, so that rounding in the sampler's distance test can never let it place
more robots than the bound allows."""


def max_fit(width: float, height: float, d: float) -> int:
    """Most points a ``width`` × ``height`` m rectangle can hold at least ``d`` m apart,
    by Oler's inequality (1961) for a convex region of area A and perimeter P:
    n ≤ (2/√3) A/d² + P/(2d) + 1. It is a theorem about every arrangement, so it
    never refuses a count the sampler could place; the hexagonal packing comes
    within the perimeter term of it."""
    d = d * (1 - PACKING_SLACK)
    bound = 2 / math.sqrt(3) * width * height / (d * d) + (width + height) / d + 1
    return int(min(bound, 2.0 ** 62))


def _first_come(p: np.ndarray, need: float, need2: float) -> np.ndarray:
    """Which of the draws ``p`` (in order) survive the test against the survivors
    before them: a draw is dropped if one kept earlier is closer than ``need``.
    Only the pairs a k-d tree finds within a slightly longer distance are tested,
    with the sampler's own arithmetic (d² = dx² + dy² < need²)."""
    keep = np.ones(len(p), dtype=bool)
    if len(p) < 2:
        return keep
    from scipy.spatial import cKDTree

    pairs = cKDTree(p).query_pairs(need * (1 + _CellGrid.MARGIN), output_type="ndarray")
    if not len(pairs):
        return keep
    pairs = np.sort(pairs, axis=1)
    d = p[pairs[:, 0]] - p[pairs[:, 1]]
    pairs = pairs[d[:, 0] ** 2 + d[:, 1] ** 2 < need2]
    # In order of the later draw: when (i, j) is reached, i's fate is final (i < j).
    for i, j in pairs[np.argsort(pairs[:, 1], kind="stable")].tolist():
        if keep[i]:
            keep[j] = False
    return keep


_REACH = np.mgrid[-2:3, -2:3].reshape(2, 1, 25)
"""Offsets of the 5 × 5 cells around a point's own that can hold a centre closer
than ``need`` (two cells of side just over ``need / 2``)."""


_FINE_REACH = np.mgrid[-9:10, -9:10].reshape(2, -1).T
"""Offsets of the fine cells (side ``need / 8``) that can lie wholly within ``need``
of a centre in the middle one."""


class _CellGrid:
    """The kept centres, hashed into square cells of side just over ``need / 2``: a
    cell's diagonal is shorter than ``need``, so it holds at most one centre, and a
    centre closer than ``need`` to a point lies within two cells of the point's cell.
    Regions too large for a dense grid of cells fall back to a k-d tree."""

    MARGIN = 1e-6
    """Relative margin on the cell side (and the k-d tree radius), far above the
    rounding of the cell index, so no close pair is ever missed."""
    MAX_CELLS = 1 << 22
    """Largest dense grid (16 MB); a region with more cells holds the robots sparsely."""

    def __init__(self, lo: tuple[float, float], hi: tuple[float, float],
                 need: float) -> None:
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.side = need / 2 * (1 + self.MARGIN)
        shape = np.floor((np.asarray(hi, dtype=float) - self.lo) / self.side) + 1
        self.dense = bool(shape[0] * shape[1] <= self.MAX_CELLS)
        self.need = need
        if self.dense:
            # two cells of padding on each side: neighbour lookups never wrap or fall off
            self.cells = np.full((int(shape[0]) + 4, int(shape[1]) + 4), -1, dtype=np.int32)

    def _index(self, p: np.ndarray) -> np.ndarray:
        return np.floor((p - self.lo) / self.side).astype(np.int64) + 2

    def add(self, p: np.ndarray, first: int) -> None:
        """Record centres ``p``, numbered from ``first`` in the caller's array."""
        if self.dense and len(p):
            ij = self._index(p)
            self.cells[ij[:, 0], ij[:, 1]] = first + np.arange(len(p))
        if self.dead is not None:
            self._mark(p)

    dead: np.ndarray | None = None
    """Fine cells (side ``need / 8``) wholly within ``need`` of one kept centre, once
    :meth:`cover` made them: a draw there is dropped without a distance test, which
    would drop it too. Speed only: the same draws are dropped either way."""
    FINE = 8            # _FINE_REACH reaches FINE + 1 cells
    MAX_FINE_CELLS = 1 << 24
    COVER_MARGIN = 1e-9
    """A fine cell is dead when its farthest corner is within need · (1 − this) of a
    centre: far above the rounding of dx² + dy² (coordinates at most
    :data:`COVER_SCALE` · need from 0), so the exact test drops every draw in it."""
    COVER_SCALE = 1e5

    def cover(self, kept: np.ndarray) -> None:
        """Start keeping :attr:`dead` (from the centres ``kept`` so far); nothing when
        the fine grid would be too large or the coordinates too far from 0."""
        if self.dead is not None or not self.dense:
            return
        self.fine = self.need / self.FINE
        shape = np.floor((self.hi - self.lo) / self.fine) + 1
        far = float(np.abs(np.concatenate([self.lo, self.hi])).max())
        if shape[0] * shape[1] > self.MAX_FINE_CELLS or far > self.COVER_SCALE * self.need:
            return
        self.dead = np.zeros((int(shape[0]), int(shape[1])), dtype=bool)
        self._mark(kept)

    def _mark(self, q: np.ndarray) -> None:
        if not len(q):
            return
        off = _FINE_REACH
        lim = (self.need * (1 - self.COVER_MARGIN)) ** 2
        top = np.asarray(self.dead.shape) - 1
        for start in range(0, len(q), 2048):
            c = q[start:start + 2048]
            cell = np.floor((c - self.lo) / self.fine).astype(np.int64)[:, None, :] + off
            inside = ((cell >= 0) & (cell <= top)).all(axis=2)
            x0 = self.lo + cell * self.fine                     # each cell's lower corner
            d = np.maximum(np.abs(x0 - c[:, None, :]), np.abs(x0 + self.fine - c[:, None, :]))
            ok = inside & (d[..., 0] ** 2 + d[..., 1] ** 2 < lim)
            self.dead[cell[ok][:, 0], cell[ok][:, 1]] = True

    def any_closer(self, p: np.ndarray, kept: np.ndarray, need2: float) -> np.ndarray:
        """For each draw of ``p``: is some centre of ``kept`` closer than ``need``
        (d² = dx² + dy² < need², the sampler's arithmetic)?"""
        hit = np.zeros(len(p), dtype=bool)
        if not len(kept):
            return hit
        if not self.dense:
            from scipy.spatial import cKDTree

            near = cKDTree(kept).query_ball_point(p, self.need * (1 + self.MARGIN))
            for a, js in enumerate(near):
                if js:
                    d = kept[js] - p[a]
                    hit[a] = bool((d[:, 0] ** 2 + d[:, 1] ** 2 < need2).any())
            return hit
        test = np.arange(len(p))
        if self.dead is not None:
            f = np.floor((p - self.lo) / self.fine).astype(np.int64)
            dead = self.dead[f[:, 0], f[:, 1]]
            hit[dead] = True
            test = test[~dead]
        ij = self._index(p[test])
        k = self.cells[ij[:, :1] + _REACH[0], ij[:, 1:] + _REACH[1]]      # (len(test), 25)
        a, b = np.nonzero(k >= 0)
        d = kept[k[a, b]] - p[test[a]]
        hit[test[a[d[:, 0] ** 2 + d[:, 1] ** 2 < need2]]] = True
        return hit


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
