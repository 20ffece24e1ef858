"""Lidar: ``rays`` rays per robot, readings are distances from the robot's surface.

Ray ``j`` points at angle ``2πj / rays`` in the world frame (ray 0 along +x;
robots are holonomic circles, so no heading matters). A reading is the
distance in m from the robot's surface to the first shape the ray hits within
``range``, or ``inf`` for none (SPEC §1.2). A shape that lies between two rays
is missed: that is the paper's "low sensitivity of the lidar".

:class:`SegmentQueryLidar` casts each ray as one pymunk ``segment_query_first``
from the robot's centre, filtered by the robot's own group so that it never
hits its own shape. It is the reference every faster lidar must match.

:class:`CastLidar` (``"fast"``, the default) gives the same readings, bit for
bit, from one compiled call per scan (:func:`cast_scan`): a uniform grid finds
each robot's neighbours, bounding boxes the obstacles and walls within reach,
and every ray is tested against those candidates with pymunk's own arithmetic
(:mod:`swarmphys.raycast`).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pymunk

from .raycast import (
    circle_alpha,
    circle_inside,
    poly_alpha,
    poly_inside,
    poly_normals,
    segment_alpha,
    segment_inside,
)
from .scenario import Lidar as LidarSpec
from .world import World, robot_filter


def ray_angles(rays: int) -> np.ndarray:
    """(rays,) ray directions in rad, counter-clockwise from +x."""
    return 2 * np.pi * np.arange(rays) / rays


class _RayLidar:
    """What every lidar shares: the ray geometry."""

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        self.spec = spec
        self.radius = radius
        self.angles = ray_angles(spec.rays)
        self.directions = np.stack([np.cos(self.angles), np.sin(self.angles)], axis=1)


class SegmentQueryLidar(_RayLidar):
    """One Python-level pymunk segment query per ray: simple, exact, the reference."""

    name = "segment"

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        super().__init__(spec, radius)
        self._filters: list = []

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Exact readings (no noise) for robots ``idx`` at ``positions`` (len(idx), 2).

        Returns (len(idx), rays) distances in m, ``inf`` where nothing is in range.
        """
        out = np.full((len(idx), self.spec.rays), np.inf)
        r, reach = self.radius, self.radius + self.spec.range
        if len(self._filters) < world.count:
            self._filters = [robot_filter(i) for i in range(world.count)]
        query = world.space.segment_query_first
        ends = (positions[:, None, :] + reach * self.directions[None, :, :]).tolist()
        for row, (start, i) in enumerate(zip(positions.tolist(), np.asarray(idx).tolist())):
            a, f = tuple(start), self._filters[i]
            for j, end in enumerate(ends[row]):
                hit = query(a, tuple(end), 0.0, f)
                if hit is not None:
                    out[row, j] = max(hit.alpha * reach - r, 0.0)
        return out


MARGIN = 1e-9
"""Relative rounding margin of the culling (× (1 + largest |coordinate|), m): far above
double-precision error (~1e-16 relative), far below any distance that matters."""


class CastLidar(_RayLidar):
    """Exact lidar in one compiled call per scan (``"fast"``): see :func:`cast_scan`."""

    name = "fast"

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        super().__init__(spec, radius)
        self._ux = np.ascontiguousarray(self.directions[:, 0])
        self._uy = np.ascontiguousarray(self.directions[:, 1])
        self._static: StaticShapes | None = None
        self._static_world: World | None = None

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray) -> np.ndarray:
        """Same contract as :meth:`SegmentQueryLidar.scan`."""
        if self._static_world is not world:
            self._static = StaticShapes(world)
            self._static_world = world
        s = self._static
        return cast_scan(np.asarray(idx, dtype=np.intp),
                         np.ascontiguousarray(positions, dtype=np.float64),
                         world.positions(), self._ux, self._uy, self.radius,
                         self.radius + self.spec.range, s.circles, s.segments,
                         s.polys, s.poly_count, s.poly_box)


class StaticShapes:
    """The world's obstacle and wall shapes as arrays for :func:`cast_scan`.

    They sit on the static body, whose transform is the identity, so pymunk's
    world-frame geometry equals the shapes' own coordinates.

    circles (C, 3): x, y, radius. segments (G, 7): ax, ay, bx, by, normal x, y,
    radius. polys (P, 4, K): rows vx, vy, nx, ny in pymunk's vertex order, the
    first ``poly_count[p]`` columns used; poly_box (P, 4): min x, min y, max x, max y.
    """

    def __init__(self, world: World) -> None:
        circles, segments, polys = [], [], []
        shapes = list(world.wall_shapes) + [s for group in world.obstacle_shapes for s in group]
        for s in shapes:
            if isinstance(s, pymunk.Circle):
                circles.append((*s.offset, s.radius))
            elif isinstance(s, pymunk.Segment):
                segments.append((*s.a, *s.b, *s.normal, s.radius))
            elif isinstance(s, pymunk.Poly):
                if s.radius != 0.0:
                    raise NotImplementedError("rounded polygons are not cast; use lidar 'segment'")
                polys.append(np.array([tuple(p) for p in s.get_vertices()], dtype=float))
            else:
                raise TypeError(f"unhandled shape {type(s).__name__}")
        self.circles = np.array(circles, dtype=float).reshape(-1, 3)
        self.segments = np.array(segments, dtype=float).reshape(-1, 7)
        k = max((len(v) for v in polys), default=0)
        self.polys = np.zeros((len(polys), 4, k))
        self.poly_count = np.array([len(v) for v in polys], dtype=np.intp)
        self.poly_box = np.zeros((len(polys), 4))
        for p, v in enumerate(polys):
            vx, vy = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
            self.polys[p, :, :len(v)] = (vx, vy, *poly_normals(vx, vy))
            self.poly_box[p] = (*v.min(axis=0), *v.max(axis=0))


@numba.njit(cache=True)
def _cell(x, y, lo_x, lo_y, h, cells_y):
    """Grid cell of the point (x, y) ≥ (lo_x, lo_y): column-major, side h."""
    return int((x - lo_x) / h) * cells_y + int((y - lo_y) / h)


@numba.njit(cache=True)
def _sort_into_cells(every, lo_x, lo_y, h, cells_x, cells_y, valid):
    """Counting sort of the ``valid`` robots with a finite centre into grid cells.

    Returns ``first`` (cells + 1,), ``who`` (valid,) and their centres ``txy``
    (valid, 2): cell c holds robots ``who[first[c]:first[c + 1]]``, by index.
    """
    cells = cells_x * cells_y
    first = np.zeros(cells + 1, dtype=np.intp)
    for i in range(len(every)):
        if math.isfinite(every[i, 0]) and math.isfinite(every[i, 1]):
            first[_cell(every[i, 0], every[i, 1], lo_x, lo_y, h, cells_y)] += 1
    for c in range(1, cells):
        first[c] += first[c - 1]          # now the end of each cell
    first[cells] = valid
    who = np.empty(valid, dtype=np.intp)
    txy = np.empty((valid, 2))
    for i in range(len(every) - 1, -1, -1):
        if math.isfinite(every[i, 0]) and math.isfinite(every[i, 1]):
            c = _cell(every[i, 0], every[i, 1], lo_x, lo_y, h, cells_y)
            first[c] -= 1
            k = first[c]
            who[k], txy[k, 0], txy[k, 1] = i, every[i, 0], every[i, 1]
    return first, who, txy


@numba.njit(cache=True)
def cast_scan(idx, positions, every, ux, uy, r, reach, circles, segments, polys,
              poly_count, poly_box):
    """(len(idx), rays) readings of robots ``idx`` at ``positions``, exactly as pymunk's
    per-ray ``segment_query_first`` reads them.

    ``every`` (N, 2) is every robot's centre (NaN: not in the world), ``ux, uy`` the
    unit ray directions, ``r`` the robots' radius, ``reach`` = r + range the ray
    length from the centre, in m; the rest is :class:`StaticShapes`.

    Ray ``j`` of robot ``idx[i]`` runs from its centre p to ``p + reach·u_j``, the
    very end points the reference hands pymunk, and is tested with
    :mod:`swarmphys.raycast` against every shape that can possibly meet it: the
    robots in the world except itself (static ones included: they keep their
    shape), the obstacles and the walls. As in ``cpSpaceSegmentQueryFirst`` the
    smallest ``alpha < 1`` is kept (a start inside or on a shape is ``alpha = 0``);
    it reads ``max(alpha·reach − r, 0)``, and ``inf`` when there is none.

    Culling drops only shapes that no ray can meet, with a margin ``eps`` =
    :data:`MARGIN` · (1 + largest |coordinate|) that dwarfs rounding, so it never
    drops a hit pymunk would report:

    * robots: a uniform grid of square cells of side ``h ≥ cut + eps`` (``cut`` =
      reach + r + eps, beyond which a robot's centre is out of every ray's reach)
      is built by a counting sort of the robots in the world, every call; a
      robot's candidates are the robots in the 3 × 3 cells around its own (a
      centre within ``cut`` is at most one cell away), then those within ``cut``,
      not itself. One whose circle holds the robot's centre is hit by every ray
      at ``alpha = 0``; otherwise a ray is cast at it only if its centre lies
      within ``r + eps`` of the ray's line and not more than ``r + eps`` behind
      the ray's start. Cells double in size while there would be more than
      4 N + 64 of them (a swarm spread far apart), which keeps the grid's memory
      and build time linear in N.
    * obstacles and walls: a shape is tested when its bounding box comes within
      ``reach + eps`` of the robot's centre in x and in y.

    The cost is O(N + cells + candidate rays), with no Python per robot.
    """
    m, rays, n = len(idx), len(ux), len(every)
    out = np.full((m, rays), np.inf)
    if m == 0:
        return out
    lo_x, lo_y, hi_x, hi_y = math.inf, math.inf, -math.inf, -math.inf
    scale, valid = 0.0, 0
    for i in range(n):
        x, y = every[i, 0], every[i, 1]
        if not (math.isfinite(x) and math.isfinite(y)):
            continue
        valid += 1
        lo_x, hi_x = min(lo_x, x), max(hi_x, x)
        lo_y, hi_y = min(lo_y, y), max(hi_y, y)
    if valid:
        scale = max(abs(lo_x), abs(hi_x), abs(lo_y), abs(hi_y))
    for row in range(m):
        if math.isfinite(positions[row, 0]) and math.isfinite(positions[row, 1]):
            scale = max(scale, abs(positions[row, 0]), abs(positions[row, 1]))
    eps = MARGIN * (1.0 + scale)
    cut = reach + r + eps
    near = r + eps

    h = cut + eps
    if valid == 0:
        lo_x = lo_y = hi_x = hi_y = 0.0
    while ((hi_x - lo_x) / h + 1.0) * ((hi_y - lo_y) / h + 1.0) > 4.0 * valid + 64.0:
        h *= 2.0
    cells_x = int((hi_x - lo_x) / h) + 1
    cells_y = int((hi_y - lo_y) / h) + 1
    first, who, txy = _sort_into_cells(every, lo_x, lo_y, h, cells_x, cells_y, valid)

    scratch = np.empty((3, rays))
    best, bx, by = scratch[0], scratch[1], scratch[2]
    for row in range(m):
        px, py = positions[row, 0], positions[row, 1]
        if not (math.isfinite(px) and math.isfinite(py)):
            continue
        me = idx[row]
        for j in range(rays):
            best[j] = math.inf
            bx[j] = px + reach * ux[j]
            by[j] = py + reach * uy[j]
        fx, fy = (px - lo_x) / h, (py - lo_y) / h
        x0, x1 = max(fx - 1.0, 0.0), min(fx + 1.0, cells_x - 1.0)
        y0, y1 = max(fy - 1.0, 0.0), min(fy + 1.0, cells_y - 1.0)
        for gx in range(int(x0), int(x1) + 1 if x1 >= x0 else 0):
            for gy in range(int(y0), int(y1) + 1 if y1 >= y0 else 0):
                c = gx * cells_y + gy
                for k in range(first[c], first[c + 1]):
                    if who[k] == me:
                        continue
                    cx, cy = txy[k, 0], txy[k, 1]
                    dx, dy = cx - px, cy - py
                    if dx * dx + dy * dy > cut * cut:
                        continue
                    if circle_inside(px, py, cx, cy, r):
                        best[:] = 0.0
                        continue
                    for j in range(rays):
                        side = dx * uy[j] - dy * ux[j]
                        if side > near or side < -near or dx * ux[j] + dy * uy[j] < -near:
                            continue
                        a = circle_alpha(px, py, bx[j], by[j], cx, cy, r)
                        if a < best[j]:
                            best[j] = a

        box_reach = reach + eps
        for s in range(len(circles)):
            cx, cy, cr = circles[s, 0], circles[s, 1], circles[s, 2]
            if (px < cx - cr - box_reach or px > cx + cr + box_reach
                    or py < cy - cr - box_reach or py > cy + cr + box_reach):
                continue
            if circle_inside(px, py, cx, cy, cr):
                best[:] = 0.0
                continue
            for j in range(rays):
                a = circle_alpha(px, py, bx[j], by[j], cx, cy, cr)
                if a < best[j]:
                    best[j] = a
        for s in range(len(segments)):
            sax, say, sbx, sby = segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]
            sr = segments[s, 6]
            if (px < min(sax, sbx) - sr - box_reach or px > max(sax, sbx) + sr + box_reach
                    or py < min(say, sby) - sr - box_reach or py > max(say, sby) + sr + box_reach):
                continue
            if segment_inside(px, py, sax, say, sbx, sby, sr):
                best[:] = 0.0
                continue
            for j in range(rays):
                a = segment_alpha(px, py, bx[j], by[j], sax, say, sbx, sby,
                                  segments[s, 4], segments[s, 5], sr)
                if a < best[j]:
                    best[j] = a
        for s in range(len(polys)):
            if (px < poly_box[s, 0] - box_reach or px > poly_box[s, 2] + box_reach
                    or py < poly_box[s, 1] - box_reach or py > poly_box[s, 3] + box_reach):
                continue
            k = poly_count[s]
            vx, vy, nx, ny = polys[s, 0, :k], polys[s, 1, :k], polys[s, 2, :k], polys[s, 3, :k]
            if poly_inside(px, py, vx, vy, nx, ny):
                best[:] = 0.0
                continue
            for j in range(rays):
                a = poly_alpha(px, py, bx[j], by[j], vx, vy, nx, ny)
                if a < best[j]:
                    best[j] = a
        for j in range(rays):
            if best[j] < 1.0:
                out[row, j] = max(best[j] * reach - r, 0.0)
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


LIDARS = {SegmentQueryLidar.name: SegmentQueryLidar, CastLidar.name: CastLidar}
"""Lidar implementations by name (``Simulation(lidar=...)``, ``swarmphys run --lidar``)."""
