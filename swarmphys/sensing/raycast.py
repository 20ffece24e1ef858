"""Exact ray casting, compiled: pymunk's own ray–shape arithmetic and the swarm's scan.

pymunk 7 (Munk2D, the Chipmunk2D fork it bundles) answers
``space.segment_query_first(a, b, 0, filter)`` by asking every candidate
shape for ``cpShapeSegmentQuery``: first a point query at the ray's start
(``alpha = 0`` when the start lies inside or on the shape), else the shape's
own segment test; the first hit is the smallest ``alpha < 1``. The
functions here evaluate the same double-precision expressions, operation
for operation and in the same order, one (ray, shape) pair per call, so
they return the very same ``alpha`` (``inf`` for a miss) rather than a
close approximation. They are numba-compiled (``cache=True``, never
``fastmath``: no reassociation, no fused multiply–add), so each
``+ − × ÷ sqrt`` rounds exactly as Chipmunk's C does on x86-64; Chipmunk's
``cpfmin``/``cpfmax``/``cpfclamp01`` are written out as the same
comparisons. The tests compare them with pymunk's ``Shape.segment_query``.

Each shape has three functions: ``*_inside`` (the point query at the ray's
start), ``*_alpha`` (the shape's own segment test) and ``*_shape_alpha``,
the two combined as ``cpShapeSegmentQuery`` combines them. Points are split
into x and y (``ax, ay`` …); the ray runs from a to b. Query radius is 0
(lidar rays are thin), so Chipmunk's ``r1 + r2`` is just the shape's radius.

:func:`cast_scan` is the fast lidar's whole scan on top of them (a grid of
the robots, bounding boxes of the static shapes, every ray of every robot
in one call); it calls ``*_inside`` once per (robot, shape) and ``*_alpha``
once per ray, which is the same arithmetic. It lives in this file because
numba's cache notices a change only in the file of the function it caches.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel

POLY_PARALLEL = 10e-6
"""Munk2D skips a polygon face when |a·n − b·n| is below this (its literal ``10e-6``)."""

DBL_MIN = 2.2250738585072014e-308
"""C's ``DBL_MIN``, which Chipmunk adds in ``cpvnormalize``."""

_jit = kernel  # never fastmath: see above


@_jit
def circle_inside(px, py, cx, cy, r):
    """``cpCircleShapePointQuery(...).distance <= 0``."""
    dx, dy = px - cx, py - cy
    return math.sqrt(dx * dx + dy * dy) - r <= 0.0


@_jit
def circle_alpha(ax, ay, bx, by, cx, cy, r):
    """``CircleSegmentQuery``: alpha of ray a→b entering the circle (c, r), inf if none."""
    dax, day = ax - cx, ay - cy
    dbx, dby = bx - cx, by - cy
    aa = dax * dax + day * day
    ab = dax * dbx + day * dby
    qa = aa - 2.0 * ab + (dbx * dbx + dby * dby)
    qb = ab - aa
    det = qb * qb - qa * (aa - r * r)
    if det >= 0.0 and qa != 0.0:  # qa = |b − a|² = 0: C's t is NaN or −inf, a miss
        t = (-qb - math.sqrt(det)) / qa
        if 0.0 <= t and t <= 1.0:
            return t
    return math.inf


@_jit
def circle_shape_alpha(ax, ay, bx, by, cx, cy, r):
    """``cpShapeSegmentQuery`` for a circle: 0 from inside, else :func:`circle_alpha`."""
    if circle_inside(ax, ay, cx, cy, r):
        return 0.0
    return circle_alpha(ax, ay, bx, by, cx, cy, r)


@_jit
def closest_distance(px, py, ax, ay, bx, by):
    """|p − ``cpClosetPointOnSegment(p, a, b)``|.

    For a segment whose squared length is 0 (a = b, or shorter than 1.5e-154 m)
    C's division gives NaN or ±inf, which the clamp turns into 1 (NaN, +inf) or
    0 (−inf); the guard gives the same t without dividing by zero.
    """
    dx, dy = ax - bx, ay - by
    num, den = dx * (px - bx) + dy * (py - by), dx * dx + dy * dy
    if den == 0.0:
        t = 0.0 if num < 0.0 else 1.0
    else:
        t = num / den
    t = t if t < 1.0 else 1.0
    t = 0.0 if 0.0 > t else t
    qx, qy = px - (bx + dx * t), py - (by + dy * t)
    return math.sqrt(qx * qx + qy * qy)


@_jit
def segment_inside(px, py, sax, say, sbx, sby, r):
    """``cpSegmentShapePointQuery(...).distance <= 0`` for the segment (sa, sb), radius r."""
    return closest_distance(px, py, sax, say, sbx, sby) - r <= 0.0


@_jit
def segment_alpha(ax, ay, bx, by, sax, say, sbx, sby, nx, ny, r):
    """``cpSegmentShapeSegmentQuery`` for (sa, sb), unit normal n, radius r (with its
    rounded end caps): alpha of the ray a→b, inf if none."""
    d = (sax - ax) * nx + (say - ay) * ny
    flip = d > 0.0
    fnx, fny = (-nx, -ny) if flip else (nx, ny)
    offx, offy = fnx * r - ax, fny * r - ay
    s_ax, s_ay = sax + offx, say + offy
    s_bx, s_by = sbx + offx, sby + offy
    dx, dy = bx - ax, by - ay
    if (dx * s_ay - dy * s_ax) * (dx * s_by - dy * s_bx) <= 0.0:
        d_off = d + (-r if flip else r)
        ad = -d_off
        bd = (dx * nx + dy * ny) - d_off
        if ad * bd < 0.0:
            return ad / (ad - bd)
        return math.inf
    if r != 0.0:
        return min(circle_alpha(ax, ay, bx, by, sax, say, r),
                   circle_alpha(ax, ay, bx, by, sbx, sby, r))
    return math.inf


@_jit
def segment_shape_alpha(ax, ay, bx, by, sax, say, sbx, sby, nx, ny, r):
    """``cpShapeSegmentQuery`` for a segment shape: 0 from inside, else :func:`segment_alpha`."""
    if segment_inside(ax, ay, sax, say, sbx, sby, r):
        return 0.0
    return segment_alpha(ax, ay, bx, by, sax, say, sbx, sby, nx, ny, r)


@_jit
def poly_inside(px, py, vx, vy, nx, ny):
    """``cpPolyShapePointQuery(...).distance <= 0`` for a polygon of radius 0.

    vx, vy, nx, ny: (K,) vertices and face normals in Chipmunk's order (face k
    runs from vertex k−1 to vertex k; n is its outward unit normal).
    """
    outside = False
    min_dist = math.inf
    for i in range(len(vx)):
        outside = outside or (nx[i] * (px - vx[i]) + ny[i] * (py - vy[i]) > 0.0)
        dist = closest_distance(px, py, vx[i - 1], vy[i - 1], vx[i], vy[i])
        if dist < min_dist:
            min_dist = dist
    return (min_dist if outside else -min_dist) - 0.0 <= 0.0


@_jit
def poly_alpha(ax, ay, bx, by, vx, vy, nx, ny):
    """``cpPolyShapeSegmentQuery`` for a polygon of radius 0 (as :func:`poly_inside`):
    alpha of the ray a→b, inf if none."""
    alpha = math.inf
    for i in range(len(vx)):
        an = ax * nx[i] + ay * ny[i]
        d = an - (vx[i] * nx[i] + vy[i] * ny[i]) - 0.0
        if d < 0.0:
            continue
        den = an - (bx * nx[i] + by * ny[i])
        if den < POLY_PARALLEL and den > -POLY_PARALLEL:
            continue
        t = d / den
        if t < 0.0 or 1.0 < t:
            continue
        px = ax * (1.0 - t) + bx * t
        py = ay * (1.0 - t) + by * t
        dt = nx[i] * py - ny[i] * px
        if nx[i] * vy[i - 1] - ny[i] * vx[i - 1] <= dt and dt <= nx[i] * vy[i] - ny[i] * vx[i]:
            alpha = t  # Chipmunk keeps the *last* face that passes
    return alpha


@_jit
def poly_shape_alpha(ax, ay, bx, by, vx, vy, nx, ny):
    """``cpShapeSegmentQuery`` for a polygon of radius 0: 0 from inside, else
    :func:`poly_alpha`."""
    if poly_inside(ax, ay, vx, vy, nx, ny):
        return 0.0
    return poly_alpha(ax, ay, bx, by, vx, vy, nx, ny)


@_jit
def poly_normals(vx, vy):
    """(nx, ny) face normals as Munk2D's ``SetVerts`` computes them:
    ``cpvnormalize(cpvrperp(v[k] − v[k−1]))`` with ``cpvnormalize(v) = v · 1/(|v| + DBL_MIN)``."""
    k = len(vx)
    nx, ny = np.empty(k), np.empty(k)
    for i in range(k):
        px, py = vy[i] - vy[i - 1], -(vx[i] - vx[i - 1])
        inv = 1.0 / (math.sqrt(px * px + py * py) + DBL_MIN)
        nx[i], ny[i] = px * inv, py * inv
    return nx, ny


# --- the whole swarm's scan -----------------------------------------------------

MARGIN = 1e-9
"""Relative rounding margin of the culling (× (1 + largest |coordinate|), m): far above
double-precision error (~1e-16 relative), far below any distance that matters."""


@_jit
def _clear_of(d2, r):
    """A point at squared distance ``d2`` from a circle's centre is surely outside the
    circle of radius ``r`` (``circle_inside`` is False, so its ``sqrt`` is not needed):
    ``d2 > r²`` by far more than their rounding (a relative 1e-12), for an ``r`` in
    [1e-140, 1e140] (neither square underflows nor overflows there). NaN is not."""
    return 1e-140 <= r <= 1e140 and d2 > r * r * (1.0 + 1e-12)


@_jit
def _cell(x, y, lo_x, lo_y, h, cells_y):
    """Grid cell of the point (x, y) ≥ (lo_x, lo_y): column-major, side h."""
    return int((x - lo_x) / h) * cells_y + int((y - lo_y) / h)


@_jit(inline="always")
def _sort_into_cells(every, lo_x, lo_y, h, cells_x, cells_y, valid):
    """Counting sort of the ``valid`` robots with a finite centre into grid cells.

    Returns ``first`` (cells + 1,), ``who`` (valid,) and their centres ``txy``
    (valid, 2): cell c holds robots ``who[first[c]:first[c + 1]]``, by index.
    """
    first = np.empty(cells_x * cells_y + 1, dtype=np.intp)
    who = np.empty(valid, dtype=np.intp)
    txy = np.empty((valid, 2))
    _cells_into(first, who, txy, every, lo_x, lo_y, h, cells_x, cells_y, valid)
    return first, who, txy


@_jit(inline="always")
def _cells_into(first, who, txy, every, lo_x, lo_y, h, cells_x, cells_y, valid):
    """:func:`_sort_into_cells` written into ``first`` (at least cells + 1 long), ``who``
    and ``txy`` (at least ``valid`` rows)."""
    cells = cells_x * cells_y
    first[:cells + 1] = 0
    for i in range(len(every)):
        if math.isfinite(every[i, 0]) and math.isfinite(every[i, 1]):
            first[_cell(every[i, 0], every[i, 1], lo_x, lo_y, h, cells_y)] += 1
    for c in range(1, cells):
        first[c] += first[c - 1]          # now the end of each cell
    first[cells] = valid
    for i in range(len(every) - 1, -1, -1):
        if math.isfinite(every[i, 0]) and math.isfinite(every[i, 1]):
            c = _cell(every[i, 0], every[i, 1], lo_x, lo_y, h, cells_y)
            first[c] -= 1
            k = first[c]
            who[k], txy[k, 0], txy[k, 1] = i, every[i, 0], every[i, 1]


@_jit(inline="always")
def cast_scan(idx, positions, every, radii, ux, uy, r, reach, circles, segments, polys,
              poly_count, poly_box):
    """:func:`cast_scan_into` of new arrays: the (len(idx), rays) readings."""
    n, rays = len(every), ux.shape[1]
    out = np.empty((len(idx), rays))
    cast_scan_into(out, np.empty(4 * n + 66, dtype=np.intp), np.empty(n, dtype=np.intp),
                   np.empty((n, 2)), np.empty((3, rays)), idx, positions, every, radii, ux, uy,
                   r, reach, circles, segments, polys, poly_count, poly_box)
    return out


@_jit(inline="always")
def cast_scan_into(out, first, who, txy, scratch, idx, positions, every, radii, ux, uy, r,
                   reach, circles, segments, polys, poly_count, poly_box):
    """The (len(idx), rays) readings of robots ``idx`` at ``positions``, exactly as
    pymunk's per-ray ``segment_query_first`` reads them, written into ``out[:len(idx)]``;
    the grid and the rays' scratch in ``first`` (room for the starts of 4 N + 65 cells:
    the grid makes at most 4 N + 64), ``who``, ``txy`` (N rows) and ``scratch``
    (3, rays), arrays the compiled run makes once a run.

    ``every`` (N, 2) is every robot's centre (NaN: not in the world), ``radii`` (N,)
    every robot's radius, ``ux, uy`` the unit ray directions in the world frame,
    (1, rays) shared by every robot (a world-frame lidar) or (len(idx), rays) one row
    per robot (robot frame), ``r`` the scanning robots' radius, ``reach`` = r + range
    the ray length from the centre, in m; the rest is
    :class:`swarmphys.sensing.lidar.StaticShapes`.

    Ray ``j`` of robot ``idx[i]`` runs from its centre p to ``p + reach·u_ij``, the
    very end points the reference hands pymunk, and is tested with
    the functions above against every shape that can possibly meet it: the
    robots in the world except itself (static ones included: they keep their
    shape), the obstacles and the walls. As in ``cpSpaceSegmentQueryFirst`` the
    smallest ``alpha < 1`` is kept (a start inside or on a shape is ``alpha = 0``);
    it reads ``max(alpha·reach − r, 0)``, and ``inf`` when there is none.

    Culling drops only shapes that no ray can meet, with a margin ``eps`` =
    :data:`MARGIN` · (1 + largest |coordinate|) that dwarfs rounding, so it never
    drops a hit pymunk would report:

    * robots: a uniform grid of square cells of side ``h ≥ cut + eps`` (``cut`` =
      reach + the largest robot radius + eps, beyond which a robot's centre is out
      of every ray's reach) is built by a counting sort of the robots in the world, every call; a
      robot's candidates are the robots in the 3 × 3 cells around its own (a
      centre within ``cut`` is at most one cell away), then those within ``cut``,
      not itself. One whose circle holds the robot's centre is hit by every ray
      at ``alpha = 0``; otherwise a ray is cast at it only if its centre lies
      within its radius + eps of the ray's line and not more than that behind
      the ray's start. Cells double in size while there would be more than
      4 N + 64 of them (a swarm spread far apart), which keeps the grid's memory
      and build time linear in N.
    * obstacles and walls: a shape is tested when its bounding box comes within
      ``reach + eps`` of the robot's centre in x and in y; a circle's rays are culled
      as a robot's are, with a margin that also grows with the circle's coordinates
      and radius.
    * a robot's ``circle_inside`` test (its ``sqrt``) is skipped when the squared
      distance is surely above the radius squared (:func:`_clear_of`).

    The cost is O(N + cells + candidate rays), with no Python per robot.
    """
    m, rays, n = len(idx), ux.shape[1], len(every)
    shared = ux.shape[0] == 1
    if positions.shape[0] != m or radii.shape[0] < n or not (shared or ux.shape[0] == m) \
            or uy.shape[0] != ux.shape[0] or uy.shape[1] != rays:
        # the bounds, checked where the arrays enter (the loops below trust them)
        raise IndexError("cast_scan: positions, radii or ray directions do not match "
                         "idx and every")
    out[:m] = np.inf
    if m == 0:
        return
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
    r_most = r
    for i in range(n):
        r_most = max(r_most, radii[i])
    cut = reach + r_most + eps

    h = cut + eps
    if valid == 0:
        lo_x = lo_y = hi_x = hi_y = 0.0
    while ((hi_x - lo_x) / h + 1.0) * ((hi_y - lo_y) / h + 1.0) > 4.0 * valid + 64.0:
        h *= 2.0
    cells_x = int((hi_x - lo_x) / h) + 1
    cells_y = int((hi_y - lo_y) / h) + 1
    if cells_x * cells_y + 1 > len(first):   # never (above): a grid of its own
        first = np.empty(cells_x * cells_y + 1, dtype=np.intp)
    _cells_into(first, who, txy, every, lo_x, lo_y, h, cells_x, cells_y, valid)
    best, bx, by = scratch[0], scratch[1], scratch[2]
    for row in range(m):
        px, py = positions[row, 0], positions[row, 1]
        if not (math.isfinite(px) and math.isfinite(py)):
            continue
        me = idx[row]
        u = 0 if shared else row   # ux[u, j], not a row view: no reference count a robot
        for j in range(rays):
            best[j] = math.inf
            bx[j] = px + reach * ux[u, j]
            by[j] = py + reach * uy[u, j]
        fx, fy = (px - lo_x) / h, (py - lo_y) / h
        x0, x1 = max(fx - 1.0, 0.0), min(fx + 1.0, cells_x - 1.0)
        y0, y1 = max(fy - 1.0, 0.0), min(fy + 1.0, cells_y - 1.0)
        if not (x0 <= x1 and y0 <= y1):   # a centre off the grid: no robot near
            x0, x1, y0, y1 = 1.0, 0.0, 1.0, 0.0
        for gx in range(int(x0), int(x1) + 1):
            for gy in range(int(y0), int(y1) + 1):
                c = gx * cells_y + gy
                for k in range(first[c], first[c + 1]):
                    if who[k] == me:
                        continue
                    cx, cy = txy[k, 0], txy[k, 1]
                    dx, dy = cx - px, cy - py
                    d2 = dx * dx + dy * dy
                    if d2 > cut * cut:
                        continue
                    rk = radii[who[k]]
                    if not _clear_of(d2, rk) and circle_inside(px, py, cx, cy, rk):
                        best[:] = 0.0
                        continue
                    near = rk + eps
                    far = rk * rk + 1e-12 * (d2 + rk * rk)
                    for j in range(rays):
                        side = dx * uy[u, j] - dy * ux[u, j]
                        if (side > near or side < -near) and side * side > far or \
                                dx * ux[u, j] + dy * uy[u, j] < -near:
                            continue
                        a = circle_alpha(px, py, bx[j], by[j], cx, cy, rk)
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
            # the robots' culling of the rays, with a margin of this circle's own size too
            dx, dy = cx - px, cy - py
            near = cr + MARGIN * (1.0 + scale + abs(cx) + abs(cy) + cr)
            far = cr * cr + 1e-12 * (dx * dx + dy * dy + cr * cr)
            for j in range(rays):
                side = dx * uy[u, j] - dy * ux[u, j]
                if (side > near or side < -near) and side * side > far or \
                        dx * ux[u, j] + dy * uy[u, j] < -near:
                    continue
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
