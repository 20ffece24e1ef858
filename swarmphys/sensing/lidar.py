"""Lidar: ``rays`` rays per robot, readings are distances from the robot's surface.

Ray ``j`` points at ``robots.lidar``'s angle ``j``
(:meth:`swarmphys.spec.robots.Lidar.ray_angles`: by default ``2πj / rays``,
ray 0 along +x) in the world frame, or, with ``frame: robot``, in the robot's
frame: the angle from its heading (the body's angle), so the rays turn with
the robot (:func:`swarmphys.sensing.observations.ray_directions`). A reading is the
distance in m from the robot's surface to the first shape the ray hits within
``range``, or ``inf`` for none (SPEC §1.2). A shape that lies between two rays
is missed: that is the paper's "low sensitivity of the lidar".

:class:`SegmentQueryLidar` casts each ray as one pymunk ``segment_query_first``
from the robot's centre, filtered by the robot's own group so that it never
hits its own shape. It is the reference every faster lidar must match.

:class:`CastLidar` (``"fast"``, the default) gives the same readings, bit for
bit, from one compiled call per scan (:func:`swarmphys.sensing.raycast.cast_scan`): a
uniform grid finds each robot's neighbours, bounding boxes the obstacles and
walls within reach, and every ray is tested against those candidates with
pymunk's own arithmetic, for any number of robots.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pymunk

from ..spec.scenario import Lidar as LidarSpec
from .observations import ray_directions
from .raycast import cast_scan, poly_normals

if TYPE_CHECKING:  # the lidar reads the world it is handed; the core builds it
    from ..core.physics.world import World


def robot_filter(i: int) -> pymunk.ShapeFilter:
    """Robot ``i``'s group: its own lidar rays skip its own shape."""
    return pymunk.ShapeFilter(group=i + 1)


class _RayLidar:
    """What every lidar shares: the ray geometry."""

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        self.spec = spec
        self.radius = radius
        self.angles = spec.ray_angles()
        """(rays,) ray angles in the lidar's frame, rad."""
        self.robot_frame = spec.frame == "robot"
        """The rays turn with the robot: :meth:`scan` needs the robots' headings."""
        self.directions = np.stack([np.cos(self.angles), np.sin(self.angles)], axis=1)
        """(rays, 2) unit ray directions in the lidar's frame."""

    def _trig(self, headings: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """World-frame cos and sin of every ray: (1, rays) for a world-frame lidar,
        (len(headings), rays) for a robot-frame one."""
        if not self.robot_frame:
            return self._ux, self._uy
        if headings is None:
            raise ValueError("a robot-frame lidar scans with the robots' headings")
        return ray_directions(self.angles, headings)


class SegmentQueryLidar(_RayLidar):
    """One Python-level pymunk segment query per ray: simple, exact, the reference."""

    name = "segment"

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        super().__init__(spec, radius)
        self._filters: list = []
        self._ux, self._uy = ray_directions(self.angles, None)

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray,
             headings: np.ndarray | None = None) -> np.ndarray:
        """Exact readings (no noise) for robots ``idx`` at ``positions`` (len(idx), 2),
        heading ``headings`` (len(idx),) rad (read only by a robot-frame lidar).

        Returns (len(idx), rays) distances in m, ``inf`` where nothing is in range.
        """
        out = np.full((len(idx), self.spec.rays), np.inf)
        r, reach = self.radius, self.radius + self.spec.range
        if len(self._filters) < world.count:
            self._filters = [robot_filter(i) for i in range(world.count)]
        query = world.space.segment_query_first
        # end points converted one robot at a time (docs/notes/performance.md)
        ux, uy = self._trig(headings)
        ends = positions[:, None, :] + reach * np.stack([ux, uy], axis=2)
        for row, (start, i) in enumerate(zip(positions.tolist(), np.asarray(idx).tolist())):
            a, f = tuple(start), self._filters[i]
            for j, end in enumerate(ends[row].tolist()):
                hit = query(a, end, 0.0, f)
                if hit is not None:
                    out[row, j] = max(hit.alpha * reach - r, 0.0)
        return out


class CastLidar(_RayLidar):
    """Exact lidar in one compiled call per scan (``"fast"``): see
    :func:`swarmphys.sensing.raycast.cast_scan`."""

    name = "fast"

    def __init__(self, spec: LidarSpec, radius: float) -> None:
        super().__init__(spec, radius)
        self._ux, self._uy = ray_directions(self.angles, None)
        self._static: StaticShapes | None = None
        self._static_world: World | None = None

    def scan(self, world: World, idx: np.ndarray, positions: np.ndarray,
             headings: np.ndarray | None = None) -> np.ndarray:
        """Same contract as :meth:`SegmentQueryLidar.scan`."""
        if self._static_world is not world:
            self._static = StaticShapes(world)
            self._static_world = world
        s = self._static
        ux, uy = self._trig(headings)
        idx = np.asarray(idx, dtype=np.intp)
        positions = np.ascontiguousarray(positions, dtype=np.float64)
        reach = self.radius + self.spec.range
        radii = np.ascontiguousarray(world.radii, dtype=np.float64)
        out = cast_scan(idx, positions, world.positions(), radii, ux, uy, self.radius,
                        reach, s.circles, s.segments, s.polys, s.poly_count, s.poly_box)
        moving = world.moving_shapes if (world.movers or world.pushed) else None
        if moving:
            # moving and pushable obstacles, where they are now; a reading is monotone in
            # the ray's alpha, so the smaller of the two scans is the scan of all shapes
            m = MovingShapes(moving)
            out = np.minimum(out, cast_scan(idx, positions, _NOBODY, _NO_RADII, ux, uy,
                                            self.radius, reach, m.circles, m.segments,
                                            m.polys, m.poly_count, m.poly_box))
        return out


_NOBODY = np.empty((0, 2))
"""No robot centres: the second scan of :meth:`CastLidar.scan` tests obstacles only."""
_NO_RADII = np.empty(0)


class StaticShapes:
    """The world's obstacle and wall shapes as arrays for
    :func:`~swarmphys.sensing.raycast.cast_scan`.

    They sit on the static body, whose transform is the identity, so pymunk's
    world-frame geometry equals the shapes' own coordinates.

    circles (C, 3): x, y, radius. segments (G, 7): ax, ay, bx, by, normal x, y,
    radius. polys (P, 4, K): rows vx, vy, nx, ny in pymunk's vertex order, the
    first ``poly_count[p]`` columns used; poly_box (P, 4): min x, min y, max x, max y.
    """

    def __init__(self, world: World) -> None:
        circles, segments, polys = [], [], []
        shapes = list(world.wall_shapes) + [s for group in world.obstacle_shapes for s in group
                                            if s.body.body_type == pymunk.Body.STATIC]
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
        self.polys, self.poly_count, self.poly_box = cast_polys(polys)


def cast_polys(polys: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static polygons (each (k, 2) vertices in pymunk's order) in :class:`StaticShapes`'
    layout: (P, 4, K) rows vx, vy, nx, ny, each one's vertex count, and its box (P, 4).
    ``run_inputs`` builds a world's without the world, from the same function."""
    k = max((len(v) for v in polys), default=0)
    rows = np.zeros((len(polys), 4, k))
    count = np.array([len(v) for v in polys], dtype=np.intp)
    box = np.zeros((len(polys), 4))
    for p, v in enumerate(polys):
        vx, vy = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
        rows[p, :, :len(v)] = (vx, vy, *poly_normals(vx, vy))
        box[p] = (*v.min(axis=0), *v.max(axis=0))
    return rows, count, box


class MovingShapes(StaticShapes):
    """The shapes of moving and pushable obstacles in world coordinates now, in the
    layout of :class:`StaticShapes` (read again every scan: they move)."""

    def __init__(self, shapes: list[pymunk.Shape]) -> None:
        self.circles, planes = world_geometry(shapes)
        self.segments = np.zeros((0, 7))
        k = max((p.shape[1] for p in planes), default=0)
        self.polys = np.zeros((len(planes), 4, k))
        self.poly_count = np.array([p.shape[1] for p in planes], dtype=np.intp)
        self.poly_box = np.zeros((len(planes), 4))
        for i, p in enumerate(planes):
            self.polys[i, :, :p.shape[1]] = p
            self.poly_box[i] = (p[0].min(), p[1].min(), p[0].max(), p[1].max())


def world_geometry(shapes: list[pymunk.Shape]) -> tuple[np.ndarray, list[np.ndarray]]:
    """Shapes on moving bodies in world coordinates, with Chipmunk's own arithmetic
    (``cpTransformPoint`` / ``cpTransformVect`` of the body's transform, whose centre of
    gravity is 0): circles (C, 3) x, y, radius, and each polygon's (4, K) rows vx, vy,
    nx, ny, the normals rotated from the local ones as Chipmunk caches them."""
    circles, polys = [], []
    for s in shapes:
        b = s.body
        rx, ry = b.rotation_vector
        px, py = b.position
        if isinstance(s, pymunk.Circle):
            ox, oy = s.offset
            circles.append((rx * ox + -ry * oy + px, ry * ox + rx * oy + py, s.radius))
            continue
        v = np.array([tuple(p) for p in s.get_vertices()], dtype=float)
        lx, ly = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
        nx, ny = poly_normals(lx, ly)
        polys.append(np.stack([rx * lx + -ry * ly + px, ry * lx + rx * ly + py,
                               rx * nx + -ry * ny, ry * nx + rx * ny]))
    return np.array(circles, dtype=float).reshape(-1, 3), polys


def add_noise(readings: np.ndarray, spec: LidarSpec, rng: np.random.Generator) -> np.ndarray:
    """``robots.lidar``'s own noise and dropout on exact readings (:func:`perturb`)."""
    if spec.noise > 0 or spec.dropout > 0:
        return perturb(readings, spec.noise, spec.dropout, spec.range, rng)
    return readings


def perturb(readings: np.ndarray, noise, dropout, max_range: float,
            rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise (σ = ``noise`` m) on hits, then ``dropout``; readings stay in
    [0, ``max_range``], and a noisy reading pushed beyond it reads as none.

    noise, dropout: one value for every reading, or (M, 1) one per robot (the
    lidar faults). Draws from ``rng`` only what is non-zero: noiseless runs
    consume nothing. The scenario's noise and a ``lidar_degrade`` fault both
    come through here.
    """
    out = readings
    if _some(noise):
        hit = np.isfinite(out)
        noisy = out + noise * rng.standard_normal(out.shape)
        out = np.where(hit, np.maximum(noisy, 0.0), np.inf)
        out[out > max_range] = np.inf
    if _some(dropout):
        lost = rng.random(out.shape) < dropout
        out = np.where(lost, np.inf, out)
    return out


def _some(x) -> bool:
    """Any of ``x`` (a number or an array) is positive; plain numbers skip numpy."""
    return x > 0 if isinstance(x, (int, float)) else bool(np.any(x > 0))


LIDARS = {SegmentQueryLidar.name: SegmentQueryLidar, CastLidar.name: CastLidar}
"""Lidar implementations by name (``Simulation(lidar=...)``, ``swarmphys run --lidar``)."""
