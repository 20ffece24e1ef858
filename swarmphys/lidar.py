"""Lidar: ``rays`` rays per robot, readings are distances from the robot's surface.

Ray ``j`` points at angle ``2πj / rays`` in the world frame (ray 0 along +x;
robots are holonomic circles, so no heading matters). A reading is the
distance in m from the robot's surface to the first shape the ray hits within
``range``, or ``inf`` for none (SPEC §1.2). A shape that lies between two rays
is missed: that is the paper's "low sensitivity of the lidar".

:class:`SegmentQueryLidar` casts each ray as one pymunk ``segment_query_first``
from the robot's centre, filtered by the robot's own group so that it never
hits its own shape. It is the reference every faster lidar must match.

:class:`CastLidar` (``"fast"``, the default) gives the same readings without
a Python call per ray: it finds each robot's candidate shapes with a k-d tree
(other robots) and bounding boxes (obstacles, walls), keeps only the rays that
can reach them, and casts those in numpy with pymunk's own arithmetic
(:mod:`swarmphys.raycast`).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
from scipy.spatial import cKDTree

from . import raycast
from .scenario import Lidar as LidarSpec
from .world import World, robot_filter


def ray_angles(rays: int) -> np.ndarray:
    """(rays,) ray directions in rad, counter-clockwise from +x."""
    return 2 * np.pi * np.arange(rays) / rays


class _RayLidar:
    """What every lidar shares: ray geometry, and pymunk's own query on chosen rays."""

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        self.spec = spec
        self.radius = radius
        self.angles = ray_angles(spec.rays)
        self.directions = np.stack([np.cos(self.angles), np.sin(self.angles)], axis=1)
        self._filters: list = []

    def _query(self, world: World, idx: np.ndarray, positions: np.ndarray,
               ends: np.ndarray, rows: list[int], rays: list[int],
               out: np.ndarray) -> np.ndarray:
        """One ``segment_query_first`` per (row, ray) pair, from the robot's centre,
        filtered by the robot's group; hits written into ``out`` as surface distances."""
        r, reach = self.radius, self.radius + self.spec.range
        if len(self._filters) < world.count:
            self._filters = [robot_filter(i) for i in range(world.count)]
        query = world.space.segment_query_first
        starts, end_list, ids = positions.tolist(), ends.tolist(), idx.tolist()
        for row, j in zip(rows, rays):
            hit = query(tuple(starts[row]), tuple(end_list[row][j]), 0.0,
                        self._filters[ids[row]])
            if hit is not None:
                out[row, j] = max(hit.alpha * reach - r, 0.0)
        return out


class SegmentQueryLidar(_RayLidar):
    """One Python-level pymunk segment query per ray: simple, exact, the reference."""

    name = "segment"

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Exact readings (no noise) for robots ``idx`` at ``positions`` (len(idx), 2).

        Returns (len(idx), rays) distances in m, ``inf`` where nothing is in range.
        """
        m, rays = len(idx), self.spec.rays
        out = np.full((m, rays), np.inf)
        reach = self.radius + self.spec.range
        ends = positions[:, None, :] + reach * self.directions[None, :, :]
        rows = np.repeat(np.arange(m), rays).tolist()
        return self._query(world, idx, positions, ends, rows, list(range(rays)) * m, out)


ANGLE_MARGIN = 1e-5
"""rad: a ray is cast at a robot when it passes within this of the robot's angular
extent. Far above floating-point error, far below the 2π/rays spacing."""

_DENSE_MAX = 64
"""Up to this many robots, robot pairs come from the full distance matrix; above, a k-d tree."""

QUERY_MAX = 160
"""At most this many candidate rays (a small swarm) are cast by pymunk itself, one query
each: cheaper than numpy's fixed cost per array operation."""


class CastLidar(_RayLidar):
    """Exact lidar without a Python call per ray (``"fast"``).

    Returns what :class:`SegmentQueryLidar` returns, bit for bit: the same
    candidate shapes, each tested with pymunk's own expressions
    (:mod:`swarmphys.raycast`), the smallest ``alpha < 1`` kept. Culling is
    conservative: a robot–robot pair is tested only on the rays within
    :data:`ANGLE_MARGIN` of the target's angular extent, a static shape only
    when its bounding box is within reach; a robot with nothing in reach
    casts no ray at all.
    """

    name = "fast"

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        super().__init__(spec, radius)
        self._static: _StaticShapes | None = None
        self._static_world: World | None = None

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Same contract as :meth:`SegmentQueryLidar.scan`."""
        m, rays = len(idx), self.spec.rays
        out = np.full((m, rays), np.inf)
        if m == 0:
            return out
        r, reach = self.radius, self.radius + self.spec.range
        ends = positions[:, None, :] + reach * self.directions[None, :, :]
        if self._static_world is not world:
            self._static = _StaticShapes(world)
            self._static_world = world
        if m * world.count <= _DENSE_MAX * _DENSE_MAX:
            few = self._few_candidates(world, idx, positions, reach)
            if few is not None:
                return self._query(world, idx, positions, ends, *few, out)
        alpha = np.full(m * rays, np.inf)
        self._robots(world, idx, positions, ends, alpha)
        self._static.cast(positions, ends, reach, alpha)
        alpha = alpha.reshape(m, rays)
        hit = alpha < 1.0
        out[hit] = np.maximum(alpha[hit] * reach - r, 0.0)
        return out

    def _few_candidates(self, world: World, idx: np.ndarray, positions: np.ndarray,
                        reach: float):
        """(rows, rays) of the rays that may hit something, when there are at most
        :data:`QUERY_MAX` of them (a small swarm); else None."""
        r = self.radius
        cut = reach + r + 1e-9
        every = world.positions()
        d = every[None, :, :] - positions[:, None, :]
        close = d[..., 0] ** 2 + d[..., 1] ** 2 <= cut * cut
        close[np.arange(len(idx)), idx] = False
        row, tgt = np.nonzero(close)
        cand = np.zeros((len(idx), self.spec.rays), dtype=bool)
        if len(row):
            ray, pair = self._rays_toward(positions[row], every[tgt])
            cand[row[pair], ray] = True
        near = self._static.near(positions, reach)
        if near is not None:
            cand[near[0]] = True
        rows, rays = np.nonzero(cand)
        return (rows.tolist(), rays.tolist()) if len(rows) <= QUERY_MAX else None

    def _robots(self, world: World, idx: np.ndarray, positions: np.ndarray,
                ends: np.ndarray, alpha: np.ndarray) -> None:
        rays, r = self.spec.rays, self.radius
        cut = r + self.spec.range + r + 1e-9
        every = world.positions()
        m, n = len(idx), len(every)
        if m * n <= _DENSE_MAX * _DENSE_MAX:
            d = every[None, :, :] - positions[:, None, :]
            close = d[..., 0] ** 2 + d[..., 1] ** 2 <= cut * cut  # NaN rows (removed) fail
            close[np.arange(m), idx] = False
            row, tgt = np.nonzero(close)
            if len(row) == 0:
                return
            # few pairs: cast every ray of each pair, (pairs, rays) at once
            got = raycast.circle_shape_alpha(
                positions[row, 0:1], positions[row, 1:2], ends[row, :, 0], ends[row, :, 1],
                every[tgt, 0:1], every[tgt, 1:2], r)
            np.minimum.at(alpha.reshape(m, rays), row, got)
            return
        present = np.flatnonzero(world.in_world)
        pairs = cKDTree(every[present]).query_pairs(cut, output_type="ndarray")
        slot = np.full(n, -1)
        slot[idx] = np.arange(m)
        a, b = present[pairs[:, 0]], present[pairs[:, 1]]
        scan_a, scan_b = slot[a], slot[b]
        row = np.concatenate([scan_a[scan_a >= 0], scan_b[scan_b >= 0]])
        tgt = np.concatenate([b[scan_a >= 0], a[scan_b >= 0]])
        if len(row) == 0:
            return
        ray, pair = self._rays_toward(positions[row], every[tgt])
        rp = row[pair]
        got = raycast.circle_shape_alpha(positions[rp, 0], positions[rp, 1],
                                         ends[rp, ray, 0], ends[rp, ray, 1],
                                         every[tgt[pair], 0], every[tgt[pair], 1], r)
        np.minimum.at(alpha, rp * rays + ray, got)

    def _rays_toward(self, start: np.ndarray, centre: np.ndarray):
        """(ray, pair) index arrays of the rays that can meet each target circle.

        A ray from ``start`` meets a circle of radius r at distance D only within
        asin(r/D) of its direction; all rays when the start is (nearly) inside.
        """
        rays, r = self.spec.rays, self.radius
        dx, dy = centre[:, 0] - start[:, 0], centre[:, 1] - start[:, 1]
        dist = np.hypot(dx, dy)
        inside = dist <= r * (1 + 1e-9) + 1e-12
        step = 2 * math.pi / rays
        half = np.arcsin(np.minimum(r / np.where(inside, 1.0, dist), 1.0)) + ANGLE_MARGIN
        phi = np.arctan2(dy, dx)
        lo = np.ceil((phi - half) / step).astype(np.intp)
        count = np.floor((phi + half) / step).astype(np.intp) - lo + 1
        whole = inside | (half >= math.pi / 2)
        count = np.where(whole, rays, np.clip(count, 0, rays))
        lo = np.where(whole, 0, lo)
        pair = np.repeat(np.arange(len(start)), count)
        first = np.cumsum(count) - count
        ray = (lo[pair] + np.arange(len(pair)) - first[pair]) % rays
        return ray, pair


class _StaticShapes:
    """The world's obstacle and wall shapes as arrays, with bounding boxes.

    They sit on the static body, whose transform is the identity, so pymunk's
    world-frame geometry equals the shapes' own coordinates.
    """

    def __init__(self, world: World) -> None:
        circles, segments, polys = [], [], {}
        shapes = list(world.wall_shapes) + [s for group in world.obstacle_shapes for s in group]
        for s in shapes:
            if isinstance(s, pymunk.Circle):
                circles.append((*s.offset, s.radius))
            elif isinstance(s, pymunk.Segment):
                segments.append((*s.a, *s.b, *s.normal, s.radius))
            elif isinstance(s, pymunk.Poly):
                if s.radius != 0.0:
                    raise NotImplementedError("rounded polygons are not cast; use lidar 'segment'")
                v = np.array([tuple(p) for p in s.get_vertices()], dtype=float)
                polys.setdefault(len(v), []).append(v)
            else:
                raise TypeError(f"unhandled shape {type(s).__name__}")
        c = np.array(circles, dtype=float).reshape(-1, 3)
        g = np.array(segments, dtype=float).reshape(-1, 7)
        self.circles, self.segments = c, g
        self.polys = []
        boxes = [np.stack([c[:, 0] - c[:, 2], c[:, 1] - c[:, 2],
                           c[:, 0] + c[:, 2], c[:, 1] + c[:, 2]], axis=1),
                 np.stack([np.minimum(g[:, 0], g[:, 2]) - g[:, 6],
                           np.minimum(g[:, 1], g[:, 3]) - g[:, 6],
                           np.maximum(g[:, 0], g[:, 2]) + g[:, 6],
                           np.maximum(g[:, 1], g[:, 3]) + g[:, 6]], axis=1)]
        for verts in polys.values():
            v = np.stack(verts)
            n = np.stack([np.stack(raycast.poly_normals(p[:, 0], p[:, 1]), axis=1) for p in v])
            self.polys.append((v, n))
            boxes.append(np.concatenate([v.min(axis=1), v.max(axis=1)], axis=1))
        sizes = [len(b) for b in boxes]
        self.box = np.concatenate(boxes).reshape(-1, 4)
        self.kind = np.repeat(np.arange(len(boxes)), sizes)  # 0 circle, 1 segment, 2+ polys
        self.local = np.concatenate([np.arange(k) for k in sizes]).astype(np.intp)

    def near(self, positions: np.ndarray, reach: float):
        """(row, shape) pairs whose bounding box is within reach of the robot's centre."""
        if len(self.box) == 0:
            return None
        m = reach + 1e-9
        box = self.box
        px, py = positions[:, 0:1], positions[:, 1:2]
        near = (px >= box[:, 0] - m) & (px <= box[:, 2] + m) & \
            (py >= box[:, 1] - m) & (py <= box[:, 3] + m)
        row, shape = np.nonzero(near)
        return (row, shape) if len(row) else None

    def cast(self, positions: np.ndarray, ends: np.ndarray, reach: float,
             alpha: np.ndarray) -> None:
        """Lower ``alpha`` (flat, row-major (robots, rays)) where a ray meets a static shape."""
        found = self.near(positions, reach)
        if found is None:
            return
        row, shape = found
        rays = ends.shape[1]
        out = alpha.reshape(-1, rays)
        kind, local = self.kind[shape], self.local[shape]
        for k in np.unique(kind):
            sel = kind == k
            rw, j = row[sel], local[sel]
            ax, ay = positions[rw, 0:1], positions[rw, 1:2]
            bx, by = ends[rw, :, 0], ends[rw, :, 1]
            if k == 0:
                c = self.circles[j]
                got = raycast.circle_shape_alpha(ax, ay, bx, by, c[:, 0:1], c[:, 1:2], c[:, 2:3])
            elif k == 1:
                g = self.segments[j][:, :, None]
                got = raycast.segment_shape_alpha(ax, ay, bx, by, *g.transpose(1, 0, 2))
            else:
                v, n = self.polys[k - 2]
                v, n = v[j][:, None], n[j][:, None]
                got = raycast.poly_shape_alpha(ax, ay, bx, by, v[..., 0], v[..., 1],
                                               n[..., 0], n[..., 1])
            np.minimum.at(out, rw, got)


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


LIDARS = {SegmentQueryLidar.name: SegmentQueryLidar, CastLidar.name: CastLidar}
"""Lidar implementations by name (``Simulation(lidar=...)``, ``swarmphys run --lidar``)."""
