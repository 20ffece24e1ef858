"""Ray–shape intersection in numpy, reproducing pymunk's own arithmetic.

pymunk 7 (Munk2D, the Chipmunk2D fork it bundles) answers
``space.segment_query_first(a, b, 0, filter)`` by asking every candidate
shape for ``cpShapeSegmentQuery``: first a point query at the ray's start
(``alpha = 0`` when the start lies inside or on the shape), else the shape's
own segment test; the first hit is the smallest ``alpha < 1``. The functions
here evaluate the same double-precision expressions, operation for
operation and in the same order, over whole arrays of (ray, shape) pairs, so
they return the very same ``alpha`` (``inf`` for a miss) rather than a close
approximation. The lidar tests check this against pymunk on every shipped
scenario and on random worlds.

Arrays are split into x and y components (``ax, ay`` …); every argument
broadcasts. Query radius is 0 (lidar rays are thin), so Chipmunk's
``r1 + r2`` is just the shape's radius.
"""

from __future__ import annotations

import numpy as np

_INF = np.inf
POLY_PARALLEL = 10e-6
"""Munk2D skips a polygon face when |a·n − b·n| is below this (its literal ``10e-6``)."""


def _divide_where(num, den, mask, fill=_INF):
    """num / den where mask, ``fill`` elsewhere (no division by zero is attempted)."""
    num, den, mask = np.broadcast_arrays(num, den, mask)
    return np.divide(num, den, out=np.full(num.shape, fill), where=mask)


def _length(x, y):
    return np.sqrt(x * x + y * y)


def circle_point_inside(px, py, cx, cy, r):
    """``cpCircleShapePointQuery(...).distance <= 0``."""
    dx, dy = px - cx, py - cy
    return _length(dx, dy) - r <= 0.0


def circle_alpha(ax, ay, bx, by, cx, cy, r):
    """``CircleSegmentQuery``: alpha of ray a→b entering the circle (c, r), inf if none."""
    dax, day = ax - cx, ay - cy
    dbx, dby = bx - cx, by - cy
    aa = dax * dax + day * day
    ab = dax * dbx + day * dby
    qa = aa - 2.0 * ab + (dbx * dbx + dby * dby)
    qb = ab - aa
    det = qb * qb - qa * (aa - r * r)
    # sqrt(max(det, 0)) is sqrt(det) wherever det >= 0, the only places kept;
    # qa = |b − a|² > 0 for a ray of non-zero length
    t = (-qb - np.sqrt(np.maximum(det, 0.0))) / qa
    return np.where((det >= 0.0) & (t >= 0.0) & (t <= 1.0), t, _INF)


def circle_shape_alpha(ax, ay, bx, by, cx, cy, r):
    """``cpShapeSegmentQuery`` for a circle: 0 from inside, else :func:`circle_alpha`."""
    inside = circle_point_inside(ax, ay, cx, cy, r)
    return np.where(inside, 0.0, circle_alpha(ax, ay, bx, by, cx, cy, r))


def _closest_on_segment(px, py, ax, ay, bx, by):
    """``cpClosetPointOnSegment(p, a, b)``."""
    dx, dy = ax - bx, ay - by
    t = (dx * (px - bx) + dy * (py - by)) / (dx * dx + dy * dy)  # shapes have length > 0
    t = np.maximum(0.0, np.minimum(t, 1.0))
    return bx + dx * t, by + dy * t


def segment_shape_alpha(ax, ay, bx, by, sax, say, sbx, sby, nx, ny, r):
    """``cpShapeSegmentQuery`` for a segment shape (sa, sb), unit normal n, radius r."""
    qx, qy = _closest_on_segment(ax, ay, sax, say, sbx, sby)
    inside = _length(ax - qx, ay - qy) - r <= 0.0

    d = (sax - ax) * nx + (say - ay) * ny
    flip = d > 0.0
    fnx, fny = np.where(flip, -nx, nx), np.where(flip, -ny, ny)
    offx, offy = fnx * r - ax, fny * r - ay
    s_ax, s_ay = sax + offx, say + offy
    s_bx, s_by = sbx + offx, sby + offy
    dx, dy = bx - ax, by - ay
    straddle = (dx * s_ay - dy * s_ax) * (dx * s_by - dy * s_bx) <= 0.0
    d_off = d + np.where(flip, -r, r)
    ad = -d_off
    bd = (dx * nx + dy * ny) - d_off
    crosses = ad * bd < 0.0  # then ad − bd ≠ 0
    face = _divide_where(ad, ad - bd, crosses)
    caps = np.minimum(circle_alpha(ax, ay, bx, by, sax, say, r),
                      circle_alpha(ax, ay, bx, by, sbx, sby, r))
    caps = np.where(np.asarray(r) != 0.0, caps, _INF)
    alpha = np.where(straddle, face, caps)
    return np.where(inside, 0.0, alpha)


def poly_shape_alpha(ax, ay, bx, by, vx, vy, nx, ny):
    """``cpShapeSegmentQuery`` for a polygon of radius 0.

    vx, vy, nx, ny: (..., K) vertices and face normals in Chipmunk's order
    (face k runs from vertex k−1 to vertex k; n is its outward unit normal),
    broadcasting against the ray arrays with a trailing axis of size K.
    """
    ax, ay, bx, by = (np.asarray(v)[..., None] for v in (ax, ay, bx, by))
    k = vx.shape[-1]
    pvx, pvy = np.roll(vx, 1, axis=-1), np.roll(vy, 1, axis=-1)

    outside = np.any(nx * (ax - vx) + ny * (ay - vy) > 0.0, axis=-1)
    qx, qy = _closest_on_segment(ax, ay, pvx, pvy, vx, vy)
    min_dist = np.min(_length(ax - qx, ay - qy), axis=-1)
    inside = np.where(outside, min_dist, -min_dist) <= 0.0

    an = ax * nx + ay * ny
    d = an - (vx * nx + vy * ny) - 0.0
    bn = bx * nx + by * ny
    den = an - bn
    usable = ~((den < POLY_PARALLEL) & (den > -POLY_PARALLEL))
    t = _divide_where(d, den, usable, fill=0.0)
    px = ax * (1.0 - t) + bx * t
    py = ay * (1.0 - t) + by * t
    dt = nx * py - ny * px
    ok = ((d >= 0.0) & usable & (t >= 0.0) & (t <= 1.0)
          & (nx * pvy - ny * pvx <= dt) & (dt <= nx * vy - ny * vx))
    # Chipmunk keeps the *last* face that passes
    last = k - 1 - np.argmax(ok[..., ::-1], axis=-1)
    t_last = np.take_along_axis(t, last[..., None], axis=-1)[..., 0]
    alpha = np.where(np.any(ok, axis=-1), t_last, _INF)
    return np.where(inside, 0.0, alpha)


def poly_normals(vx: np.ndarray, vy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Face normals as Munk2D's ``SetVerts`` computes them:
    ``cpvnormalize(cpvrperp(v[k] − v[k−1]))`` with ``cpvnormalize(v) = v · 1/(|v| + DBL_MIN)``."""
    ex, ey = vx - np.roll(vx, 1), vy - np.roll(vy, 1)
    px, py = ey, -ex
    inv = 1.0 / (_length(px, py) + np.finfo(float).tiny)
    return px * inv, py * inv
