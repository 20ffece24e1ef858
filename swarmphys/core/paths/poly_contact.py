"""Munk2D's circle–polygon narrow phase (``CircleToPoly``), reproduced for the compiled
run's robot–box and robot–polygon contacts (issue 22).

pymunk finds a robot (circle, centre c, radius r) touching a convex polygon (its
vertices v₀ … v_{k−1} in pymunk's hull order, rounding radius ρ) with GJK on their
Minkowski difference, the polygon's vertices minus c (``cpCollision.c``):

- the start: the vertex pair a cached collision id names, or else the supports along
  ± ``perp(centre(bb_circle) − centre(bb_poly))`` (``cpBBCenter``: ``l·0.5 + r·0.5``);
- ``GJKRecurse``: flip the edge (v₀, v₁) when the origin is to its left
  (``cpCheckPointGreater``), take t = ``ClosestT`` = −clamp(δ·(v₀ + v₁)/|δ|², −1, 1)
  with δ = v₁ − v₀, search along ``perp(δ)`` (or −``LerpT(v₀, v₁, t)`` at an end),
  hand a triangle holding the origin to EPA, stop when the new support is no further
  along the axis (``cpCheckAxis``), else keep the endpoint with the smaller
  ``ClosestDist`` (at most 30 iterations);
- EPA (the centre inside the polygon): grow the hull towards its edge closest to the
  origin until the support repeats a vertex or lies inside (at most 30);
- ``ClosestPointsNew``: p = ``LerpT(v₀, v₁, t)`` = v₀·(½ − t/2) + v₁·(½ + t/2),
  n = ``cpvnormalize(rperp(δ))`` (v·(1/(|v| + DBL_MIN))), d = n·p; at a vertex
  (t = ±1 with d > 0) n = p·(1/(|p| + DBL_MIN)) and d = |p|; the robot-side point
  ``LerpT(c, c, t)``;
- they touch when d ≤ r + ρ (after ``cpBBIntersects`` of their boxes); the contact
  normal is n (robot → polygon) and ``cpCollisionInfoPushContact``'s robot-side point
  is ``LerpT(c, c, t) + n·r``.

Every product, sum and comparison is written in the order of the C source, so the
answer is pymunk's bit for bit (tests/core/test_poly_contact.py against pymunk itself).

**The cached id.** GJK starts from the id the broad phase cached for the pair, the
vertex pair of its last answer, and the start can change the answer where the origin
lies on the border of two features (a robot centre on the line of a box's edge, past
its corner). Chipmunk's bounding-box tree keeps that id with the pair of leaves
(``cpBBTree``'s ``Pair``) and forgets it when the robot's leaf is re-inserted: when
the robot's box leaves its fattened box (``LeafUpdate``: ``cpBBContainsBB``; the new
fattened box is the box grown by 0.1f of its size on each side, ``GetBB`` with the
body's velocity, which the kinematic model leaves at zero). In that substep the pair
is tested with id 0 and its answer is not kept; otherwise the answer's id is kept
(:func:`fattened`, :func:`robot_polygon`).
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import kernel

POLY_HEAD = 8
"""The columns of a contact polygon's row before its vertices (``run_inputs.poly_rows``):
k, entity code, category, rounding radius, and its box l, b, r, t."""

DBL_MIN = 2.2250738585072014e-308
"""``CPFLOAT_MIN`` (C's ``DBL_MIN``), the term ``cpvnormalize`` adds to a length."""
COEF = float(np.float32(0.1))
"""``GetBB``'s ``0.1f``: the fraction of a leaf's size its box is fattened by."""
MAX_GJK, MAX_EPA = 30, 30
"""``MAX_GJK_ITERATIONS``, ``MAX_EPA_ITERATIONS``."""


@kernel
def _greater(ax, ay, bx, by, cx, cy):
    """``cpCheckPointGreater(a, b, c)``: c is to the left of the segment (a, b)."""
    return (by - ay) * (ax + bx - 2.0 * cx) > (bx - ax) * (ay + by - 2.0 * cy)


@kernel
def _closest_t(ax, ay, bx, by):
    """``ClosestT(a, b)``: the t in [−1, 1] of the point of (a, b) closest to 0."""
    dx, dy = bx - ax, by - ay
    d2 = dx * dx + dy * dy
    if d2 == 0.0:
        return 0.0
    f = (dx * (ax + bx) + dy * (ay + by)) / d2
    f = f if f > -1.0 else -1.0   # cpfclamp: cpfmin(cpfmax(f, −1), 1)
    f = f if f < 1.0 else 1.0
    return -f


@kernel
def _lerp_t(ax, ay, bx, by, t):
    """``LerpT(a, b, t)``: a·(½ − t/2) + b·(½ + t/2)."""
    ht = 0.5 * t
    return ax * (0.5 - ht) + bx * (0.5 + ht), ay * (0.5 - ht) + by * (0.5 + ht)


@kernel
def _closest_dist(ax, ay, bx, by):
    """``ClosestDist(a, b)``: the squared distance of (a, b) from 0."""
    x, y = _lerp_t(ax, ay, bx, by, _closest_t(ax, ay, bx, by))
    return x * x + y * y


@kernel
def _support(vx, vy, count, nx, ny):
    """``PolySupportPointIndex``: the first vertex furthest along n."""
    best = -np.inf
    index = 0
    for i in range(count):
        d = vx[i] * nx + vy[i] * ny
        if d > best:
            best = d
            index = i
    return index


@kernel
def _closest_points(cx, cy, vx, vy, i0, i1):
    """``ClosestPointsNew`` of the Minkowski edge (v[i0] − c, v[i1] − c): (the robot-side
    point x, y, n x, n y, d, id)."""
    ax, ay = vx[i0] - cx, vy[i0] - cy
    bx, by = vx[i1] - cx, vy[i1] - cy
    t = _closest_t(ax, ay, bx, by)
    px, py = _lerp_t(ax, ay, bx, by, t)
    qx, qy = _lerp_t(cx, cy, cx, cy, t)
    cid = (i0 & 0xFFFF) << 16 | (i1 & 0xFFFF)
    dx, dy = bx - ax, by - ay
    rx, ry = dy, -dx   # cpvrperp
    inv = 1.0 / (math.sqrt(rx * rx + ry * ry) + DBL_MIN)
    nx, ny = rx * inv, ry * inv
    d = nx * px + ny * py
    if d <= 0.0 or (-1.0 < t and t < 1.0):
        return qx, qy, nx, ny, d, cid
    d2 = math.sqrt(px * px + py * py)
    inv2 = 1.0 / (d2 + DBL_MIN)
    return qx, qy, px * inv2, py * inv2, d2, cid


@kernel
def _epa(cx, cy, vx, vy, count, i0, i1, i2):
    """``EPA`` from the triangle (v[i0], v[i1], v[i2]) − c holding the origin."""
    size = 3 + MAX_EPA + 1
    hull = np.empty(size, dtype=np.int64)
    hull2 = np.empty(size, dtype=np.int64)
    hull[0], hull[1], hull[2] = i0, i1, i2
    n = 3
    iteration = 1
    while True:
        mini = 0
        best = np.inf
        i = n - 1
        for j in range(n):
            d = _closest_dist(vx[hull[i]] - cx, vy[hull[i]] - cy, vx[hull[j]] - cx,
                              vy[hull[j]] - cy)
            if d < best:
                best = d
                mini = i
            i = j
        a, b = hull[mini], hull[(mini + 1) % n]
        ax, ay = vx[a] - cx, vy[a] - cy
        bx, by = vx[b] - cx, vy[b] - cy
        p = _support(vx, vy, count, -(by - ay), bx - ax)   # cpvperp(b − a)
        px, py = vx[p] - cx, vy[p] - cy
        if p != a and p != b and _greater(ax, ay, bx, by, px, py) and iteration < MAX_EPA:
            hull2[0] = p
            m = 1
            for k in range(n):
                index = (mini + 1 + k) % n
                h0 = hull2[m - 1]
                h1 = hull[index]
                h2 = hull[(index + 1) % n] if k + 1 < n else p
                if _greater(vx[h0] - cx, vy[h0] - cy, vx[h2] - cx, vy[h2] - cy,
                            vx[h1] - cx, vy[h1] - cy):
                    hull2[m] = h1
                    m += 1
            hull, hull2 = hull2, hull
            n = m
            iteration += 1
        else:
            return _closest_points(cx, cy, vx, vy, a, b)


@kernel
def _gjk(cx, cy, r, vx, vy, count, bb, cid):
    """``GJK`` of the circle (c, r) and the polygon (vertices v, box ``bb`` l, b, r, t)
    from the cached id ``cid`` (0: none): what :func:`_closest_points` returns."""
    if cid != 0:
        i0 = (cid >> 16) & 0xFF
        i1 = cid & 0xFF
        i0 = i0 if i0 < count else 0   # ShapePoint: a polygon may have fewer vertices now
        i1 = i1 if i1 < count else 0
    else:
        ox = (cx - r) * 0.5 + (cx + r) * 0.5 - (bb[0] * 0.5 + bb[2] * 0.5)
        oy = (cy - r) * 0.5 + (cy + r) * 0.5 - (bb[1] * 0.5 + bb[3] * 0.5)
        i0 = _support(vx, vy, count, -oy, ox)   # cpvperp(axis)
        i1 = _support(vx, vy, count, oy, -ox)
    iteration = 1
    while True:
        if iteration > MAX_GJK:
            return _closest_points(cx, cy, vx, vy, i0, i1)
        ax, ay = vx[i0] - cx, vy[i0] - cy
        bx, by = vx[i1] - cx, vy[i1] - cy
        if _greater(bx, by, ax, ay, 0.0, 0.0):   # the origin behind the axis: flip
            i0, i1 = i1, i0
            continue
        t = _closest_t(ax, ay, bx, by)
        if -1.0 < t and t < 1.0:
            nx, ny = -(by - ay), bx - ax
        else:
            lx, ly = _lerp_t(ax, ay, bx, by, t)
            nx, ny = -lx, -ly
        p = _support(vx, vy, count, nx, ny)
        px, py = vx[p] - cx, vy[p] - cy
        if _greater(px, py, ax, ay, 0.0, 0.0) and _greater(bx, by, px, py, 0.0, 0.0):
            return _epa(cx, cy, vx, vy, count, i0, p, i1)
        da, db = ax * nx + ay * ny, bx * nx + by * ny
        if px * nx + py * ny <= (da if da > db else db):   # cpCheckAxis
            return _closest_points(cx, cy, vx, vy, i0, i1)
        if _closest_dist(ax, ay, px, py) < _closest_dist(px, py, bx, by):
            i1 = p
        else:
            i0 = p
        iteration += 1


@kernel
def circle_to_poly(cx, cy, r, vx, vy, count, radius, bb, cid):
    """``CircleToPoly`` (module docstring), the boxes' ``cpBBIntersects`` first:
    (touching, n x, n y, the robot-side point x, y, the id to cache; −1 when the boxes
    do not meet, which keeps the cached one)."""
    if not (cx - r <= bb[2] and bb[0] <= cx + r and cy - r <= bb[3] and bb[1] <= cy + r):
        return False, 0.0, 0.0, 0.0, 0.0, -1
    qx, qy, nx, ny, d, new = _gjk(cx, cy, r, vx, vy, count, bb, cid)
    if d <= r + radius:
        return True, nx, ny, qx + nx * r, qy + ny * r, new
    return False, 0.0, 0.0, 0.0, 0.0, new


@kernel
def fattened(x, y, r, box):
    """The robot's box at (x, y) inside its leaf's fattened ``box`` (l, b, r, t), as
    ``LeafUpdate`` asks; when not, ``box`` becomes ``GetBB``'s new one (the box grown by
    :data:`COEF` of its size on each side) and the result is False (re-inserted)."""
    lo_x, lo_y, hi_x, hi_y = x - r, y - r, x + r, y + r
    if box[0] <= lo_x and box[2] >= hi_x and box[1] <= lo_y and box[3] >= hi_y:
        return True
    gx, gy = (hi_x - lo_x) * COEF, (hi_y - lo_y) * COEF
    box[0], box[1] = lo_x + min(-gx, 0.0), lo_y + min(-gy, 0.0)
    box[2], box[3] = hi_x + max(gx, 0.0), hi_y + max(gy, 0.0)
    return False
