"""Ray–shape intersection, compiled, reproducing pymunk's own arithmetic.

pymunk 7 (Munk2D, the Chipmunk2D fork it bundles) answers
``space.segment_query_first(a, b, 0, filter)`` by asking every candidate
shape for ``cpShapeSegmentQuery``: first a point query at the ray's start
(``alpha = 0`` when the start lies inside or on the shape), else the shape's
own segment test; the first hit is the smallest ``alpha < 1``. The functions
here evaluate the same double-precision expressions, operation for
operation and in the same order, one (ray, shape) pair per call, so they
return the very same ``alpha`` (``inf`` for a miss) rather than a close
approximation. They are numba-compiled (``cache=True``, never ``fastmath``:
no reassociation, no fused multiply–add), so each ``+ − × ÷ sqrt`` rounds
exactly as Chipmunk's C does. Chipmunk's ``cpfmin``/``cpfmax`` are written
out as the same comparisons. :mod:`swarmphys.lidar` calls them from its scan
kernel; the tests compare them with pymunk's ``Shape.segment_query``.

Each shape has three functions: ``*_inside`` (the point query at the ray's
start), ``*_alpha`` (the shape's own segment test) and ``*_shape_alpha``, the
two combined as ``cpShapeSegmentQuery`` combines them. A scan calls
``*_inside`` once per (robot, shape) and ``*_alpha`` once per ray, which is
the same arithmetic. Points are split into x and y (``ax, ay`` …); the ray
runs from a to b.
Query radius is 0 (lidar rays are thin), so Chipmunk's ``r1 + r2`` is just
the shape's radius.
"""

from __future__ import annotations

import math

import numba
import numpy as np

POLY_PARALLEL = 10e-6
"""Munk2D skips a polygon face when |a·n − b·n| is below this (its literal ``10e-6``)."""

DBL_MIN = 2.2250738585072014e-308
"""C's ``DBL_MIN``, which Chipmunk adds in ``cpvnormalize``."""

_jit = numba.njit(cache=True)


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
    if det >= 0.0:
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
    """|p − ``cpClosetPointOnSegment(p, a, b)``| (segment of non-zero length)."""
    dx, dy = ax - bx, ay - by
    t = (dx * (px - bx) + dy * (py - by)) / (dx * dx + dy * dy)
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
