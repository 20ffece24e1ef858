"""The compiled ray–shape tests return pymunk's own ``alpha``, bit for bit.

Each function is compared with ``Shape.segment_query`` of the same pymunk
shape (static body, identity transform) on many seeded random rays,
including the awkward ones: rays that start inside or exactly on a shape,
rays parallel to a face, rays grazing a circle or a segment's rounded end.
"""

import math

import numpy as np
import pymunk
import pytest

from swarmphys.sensing import raycast

RNG_SEED = 20240611


def pymunk_alpha(shape: pymunk.Shape, a, b) -> float:
    """alpha of pymunk's hit, inf for none (the Shape-level query, radius 0)."""
    info = shape.segment_query(tuple(a), tuple(b), 0.0)
    return math.inf if info is None else info.alpha


def random_rays(rng, n, centre, spread, length):
    a = centre + rng.uniform(-spread, spread, size=(n, 2))
    ang = rng.uniform(0, 2 * math.pi, n)
    b = a + length * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return a, b


def awkward_rays(points):
    """Rays starting exactly at ``points`` (vertices, boundary points) in 12 directions."""
    ang = 2 * np.pi * np.arange(12) / 12
    d = 0.6 * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    a = np.repeat(np.asarray(points, float), 12, axis=0)
    return a, a + np.tile(d, (len(points), 1))


def each_ray(fn, a, b, *shape) -> np.ndarray:
    """``fn`` (one ray per call) over the rays a[i] → b[i]."""
    return np.array([fn(p[0], p[1], q[0], q[1], *shape) for p, q in zip(a, b)])


def assert_same(shape, a, b, ours):
    theirs = np.array([pymunk_alpha(shape, p, q) for p, q in zip(a, b)])
    bad = ~((theirs == ours) | (np.isinf(theirs) & np.isinf(ours)))
    assert not bad.any(), (f"{bad.sum()} of {len(a)} rays differ, first: a={a[bad][0]}, "
                           f"b={b[bad][0]}, pymunk {theirs[bad][0]!r}, ours {ours[bad][0]!r}")
    assert np.isfinite(theirs).sum() > len(a) // 10   # the sample really hits the shape


@pytest.mark.parametrize("radius", [0.1, 0.5, 1.3])
def test_circle_matches_pymunk(radius):
    rng = np.random.default_rng(RNG_SEED)
    space = pymunk.Space()
    c = np.array([2.0, -1.0])
    shape = pymunk.Circle(space.static_body, radius, tuple(c))
    space.add(shape)
    a, b = random_rays(rng, 3000, c, radius + 0.6, 0.6)
    ang = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    rim = c + radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    a2, b2 = awkward_rays(np.vstack([rim, c]))
    a, b = np.vstack([a, a2]), np.vstack([b, b2])
    ours = each_ray(raycast.circle_shape_alpha, a, b, c[0], c[1], radius)
    assert_same(shape, a, b, ours)


@pytest.mark.parametrize("radius", [1e-7, 1e-6])
def test_the_scan_sees_a_small_obstacle_circle_as_pymunk_does(radius):
    """``cast_scan`` against one small obstacle circle far along long rays (reach 30 m,
    a circle of 0.1-1 µm, allowed in a 40 m arena: sizes ≥ 1e-9 of its side) gives
    pymunk's readings ray by ray. The rays pass the rim by 1 nm to 1 µm: there
    ``CircleSegmentQuery``'s discriminant is mostly rounding (its error grows as
    distance² / radius), so pymunk counts some misses as hits, and a cull of the rays
    by their distance from the centre must leave those to the exact test."""
    rng = np.random.default_rng(RNG_SEED)
    rays, reach, r = 12, 30.0, 0.1
    ang = 2 * np.pi * np.arange(rays) / rays
    ux, uy = np.cos(ang)[None], np.sin(ang)[None]
    hits = 0
    for k in range(240):
        p = rng.uniform(1.0, 9.0, 2)
        j = k % rays
        normal = np.array([-uy[0, j], ux[0, j]]) * (1 if k % 2 else -1)
        c = p + rng.uniform(10.0, 25.0) * np.array([ux[0, j], uy[0, j]]) + \
            (radius + 10.0 ** rng.uniform(-9, -6)) * normal
        space = pymunk.Space()
        shape = pymunk.Circle(space.static_body, radius, tuple(c))
        space.add(shape)
        ends = p + reach * np.stack([ux[0], uy[0]], axis=1)
        want = np.full(rays, np.inf)
        for i, end in enumerate(ends.tolist()):
            alpha = pymunk_alpha(shape, p, end)
            if alpha < 1.0:
                want[i] = max(alpha * reach - r, 0.0)
        got = raycast.cast_scan(np.array([0]), p[None], p[None], np.array([r]), ux, uy, r,
                                reach, np.array([[c[0], c[1], radius]]), np.zeros((0, 7)),
                                np.zeros((0, 4, 0)), np.zeros(0, dtype=np.intp),
                                np.zeros((0, 4)))[0]
        np.testing.assert_array_equal(got, want, err_msg=f"p={p.tolist()}, c={c.tolist()}")
        hits += bool(np.isfinite(want[j]))
    assert 0 < hits < 240   # pymunk's rounding counts some passing rays as hits


@pytest.mark.parametrize("thickness", [0.0, 0.05, 0.5])
def test_segment_matches_pymunk(thickness):
    rng = np.random.default_rng(RNG_SEED + 1)
    space = pymunk.Space()
    p, q = np.array([1.0, 1.0]), np.array([2.3, 1.7])
    r = thickness / 2
    shape = pymunk.Segment(space.static_body, tuple(p), tuple(q), r)
    space.add(shape)
    a, b = random_rays(rng, 3000, (p + q) / 2, 1.4, 0.6)
    along = p + np.outer(np.linspace(-0.2, 1.2, 15), q - p)
    a2, b2 = awkward_rays(np.vstack([along, p, q]))
    a, b = np.vstack([a, a2]), np.vstack([b, b2])
    n = np.array(shape.normal)
    ours = each_ray(raycast.segment_shape_alpha, a, b, p[0], p[1], q[0], q[1], n[0], n[1], r)
    assert_same(shape, a, b, ours)


_hw, _hh, _t = 0.6, 0.3, 0.5
POLYGONS = {
    "unit box": [(0, 0), (1, 0), (1, 1), (0, 1)],
    "rotated box": [(2 + math.cos(_t) * x - math.sin(_t) * y,
                     1 + math.sin(_t) * x + math.cos(_t) * y)
                    for x, y in ((-_hw, -_hh), (_hw, -_hh), (_hw, _hh), (-_hw, _hh))],
    "quad": [(13.5, 5.0), (14.5, 5.5), (14.0, 6.8), (13.2, 6.2)],
    "clockwise triangle": [(0, 0), (0, 1), (1, 0)],
    "hexagon": [(math.cos(k * math.pi / 3), math.sin(k * math.pi / 3)) for k in range(6)],
}


@pytest.mark.parametrize("name", sorted(POLYGONS))
def test_polygon_matches_pymunk(name):
    rng = np.random.default_rng(RNG_SEED + 2)
    space = pymunk.Space()
    shape = pymunk.Poly(space.static_body, POLYGONS[name])
    space.add(shape)
    v = np.array([tuple(p) for p in shape.get_vertices()])      # pymunk's hull order
    vx, vy = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
    nx, ny = raycast.poly_normals(vx, vy)
    centre = v.mean(axis=0)
    size = np.ptp(v, axis=0).max()
    a, b = random_rays(rng, 3000, centre, size, 0.6)
    mids = (v + np.roll(v, 1, axis=0)) / 2
    a2, b2 = awkward_rays(np.vstack([v, mids, centre]))
    # rays parallel to each face, just outside it
    a3 = mids + 1e-7 * np.stack([nx, ny], axis=1)
    b3 = a3 + 0.6 * np.stack([-ny, nx], axis=1)
    # ... and nearly parallel, crossing the face's plane (|a·n − b·n| < POLY_PARALLEL)
    tangent, normal = np.stack([-ny, nx], axis=1), np.stack([nx, ny], axis=1)
    a4 = np.vstack([mids + 1e-7 * normal] * 2)
    b4 = a4 + np.vstack([0.6 * tangent - 3e-6 * normal, -0.6 * tangent - 3e-6 * normal])
    # rays through each vertex from its outer cone: both faces at the corner can pass
    n_next = np.roll(normal, -1, axis=0)
    cone = [np.cos(t) * normal + np.sin(t) * n_next for t in np.linspace(0.05, 1.5, 12)]
    d5 = np.vstack(cone) / np.linalg.norm(np.vstack(cone), axis=1)[:, None]
    a5 = np.tile(v, (len(cone), 1)) + 0.3 * d5
    b5 = a5 - 0.6 * d5
    a, b = np.vstack([a, a2, a3, a4, a5]), np.vstack([b, b2, b3, b4, b5])
    ours = each_ray(raycast.poly_shape_alpha, a, b, vx, vy, nx, ny)
    assert_same(shape, a, b, ours)


def test_poly_normals_are_pymunks():
    # pymunk's poly query reports the face normal it used: compare on face hits
    space = pymunk.Space()
    shape = pymunk.Poly(space.static_body, POLYGONS["rotated box"])
    space.add(shape)
    v = np.array([tuple(p) for p in shape.get_vertices()])
    nx, ny = raycast.poly_normals(np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1]))
    mids = (v + np.roll(v, 1, axis=0)) / 2
    for k, m in enumerate(mids):
        n = np.array([nx[k], ny[k]])
        info = shape.segment_query(tuple(m + 0.3 * n), tuple(m - 0.3 * n), 0.0)
        assert (info.normal.x, info.normal.y) == (nx[k], ny[k])


def one_circle_scan(p, circle, r=0.1, reach=1.1, rays=12):
    """cast_scan of one robot at ``p`` against one obstacle circle (x, y, radius), and the
    same readings ray by ray from ``circle_shape_alpha`` (pymunk's alpha, above)."""
    ang = 2 * np.pi * np.arange(rays) / rays
    ux, uy = np.cos(ang)[None], np.sin(ang)[None]
    got = raycast.cast_scan(np.array([0]), p[None], p[None], np.array([r]), ux, uy, r, reach,
                            np.array([circle], dtype=float), np.zeros((0, 7)),
                            np.zeros((0, 4, 0)), np.zeros(0, dtype=np.intp), np.zeros((0, 4)))
    want = np.full(rays, np.inf)
    for j in range(rays):
        a = raycast.circle_shape_alpha(p[0], p[1], p[0] + reach * ux[0, j],
                                       p[1] + reach * uy[0, j], *circle)
        if a < 1.0:
            want[j] = max(a * reach - r, 0.0)
    return got[0], want


def test_the_scan_culls_no_ray_that_grazes_an_obstacle_circle():
    # an obstacle's rim on ray j's line, give or take an ulp (whether it is a hit is
    # decided by rounding), small and huge circles: the rays the scan culls are misses
    rng = np.random.default_rng(5)
    rays, grazed = 12, 0
    for k in range(480):
        p = rng.uniform(-5.0, 5.0, 2)
        j = k % rays
        u = np.array([math.cos(2 * math.pi * j / rays), math.sin(2 * math.pi * j / rays)])
        side = np.array([-u[1], u[0]]) * (1 if k % 2 else -1)
        cr = (0.05, 0.3, 2.0, 1e6)[k % 4]
        c = p + rng.uniform(0.3, 0.9) * u + cr * (1 + rng.uniform(-3e-16, 3e-16)) * side
        got, want = one_circle_scan(p, (c[0], c[1], cr))
        np.testing.assert_array_equal(got, want)
        grazed += bool(np.isfinite(want[j]))
    assert 0 < grazed < 480   # rounding goes both ways


def test_the_inside_test_is_skipped_only_where_it_would_say_outside():
    rng = np.random.default_rng(6)
    for r in (0.0, 1e-200, 1e-141, 1e-140, 0.1, 1.0, 1e140, 1e141, math.inf, math.nan):
        for _ in range(300):
            ang = rng.uniform(0, 2 * math.pi)
            d = r * (1 + rng.integers(-4, 5) * 2.0 ** -52) if math.isfinite(r) and r else \
                rng.choice([0.0, 1e-300, 1.0, math.inf, math.nan])
            dx, dy = d * math.cos(ang), d * math.sin(ang)
            if raycast._clear_of(dx * dx + dy * dy, r):
                assert not raycast.circle_inside(0.0, 0.0, dx, dy, r)
    assert raycast._clear_of(4.0, 1.0) and not raycast._clear_of(1.0, 1.0)
    assert not raycast._clear_of(math.nan, 1.0) and not raycast._clear_of(4.0, math.inf)
