"""Munk2D's circle–polygon narrow phase as swarmphys.core.paths.poly_contact reproduces it, against
pymunk itself: a circle body moved along a path by writing its position and stepping the
space (the kinematic model's detection), a begin and separate callback recording pymunk's
contacts, and the kernel fed the same positions with its cached GJK id and fattened leaf
box. Every begin (its substep, normal and ``point_a``) and every separate must be the same,
bit for bit, on boxes, rotated boxes and convex polygons, for paths that hit faces, graze
them, hit corners and run along an edge's line past its corner (where GJK's start decides
the answer)."""

import math

import numpy as np
import pymunk
import pytest

from swarmphys.core.paths import poly_contact


def pymunk_contacts(verts, r: float, path: np.ndarray) -> list[tuple]:
    space = pymunk.Space(threaded=False)
    poly = pymunk.Poly(space.static_body, verts)
    poly.collision_type = 2
    body = pymunk.Body(1.0, pymunk.moment_for_circle(1.0, 0, r))
    body.position = (float(path[0, 0]), float(path[0, 1]))
    circle = pymunk.Circle(body, r)
    circle.collision_type = 1
    space.add(poly, body, circle)
    got: list[tuple] = []
    k = [0]

    def begin(arb, space, data):
        arb.process_collision = False
        p = arb.contact_point_set.points[0].point_a
        got.append(("begin", k[0], arb.normal.x, arb.normal.y, p.x, p.y))

    def separate(arb, space, data):
        if k[0] < len(path):   # not the separates of the space's removal
            got.append(("separate", k[0]))

    space.on_collision(1, 2, begin=begin, separate=separate)
    for k[0] in range(1, len(path)):
        body.position = (float(path[k[0], 0]), float(path[k[0], 1]))
        space.step(0.01)
    k[0] = len(path)
    return got, np.array(poly.get_vertices(), dtype=float)


def kernel_contacts(v: np.ndarray, r: float, path: np.ndarray,
                    keep_ids: bool = False) -> list[tuple]:
    """The kernel's contacts along ``path``; ``keep_ids``: never forget the cached id (what
    pymunk would do if the robot's leaf were never re-inserted), to show that it matters."""
    vx, vy = np.ascontiguousarray(v[:, 0]), np.ascontiguousarray(v[:, 1])
    bb = np.array([vx.min(), vy.min(), vx.max(), vy.max()])
    box = np.full(4, np.nan)
    poly_contact.fattened(path[0, 0], path[0, 1], r, box)
    cid, was, out = 0, False, []
    for k in range(1, len(path)):
        x, y = float(path[k, 0]), float(path[k, 1])
        kept = poly_contact.fattened(x, y, r, box) or keep_ids
        now, nx, ny, qx, qy, new = poly_contact.circle_to_poly(x, y, r, vx, vy, len(vx), 0.0,
                                                               bb, cid if kept else 0)
        cid = 0 if not kept else (new if new >= 0 else cid)
        if now and not was:
            out.append(("begin", k, nx, ny, x + (qx - x), y + (qy - y)))
        elif was and not now:
            out.append(("separate", k))
        was = now
    return out


def box(cx, cy, w, h, angle):
    c, s = math.cos(angle), math.sin(angle)
    return [(cx + c * x - s * y, cy + s * x + c * y)
            for x, y in ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))]


def random_case(rng: np.random.Generator):
    kind = rng.integers(3)
    if kind == 0:
        verts = box(5.0, 5.0, rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0), 0.0)
    elif kind == 1:
        verts = box(5.0, 5.0, rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0),
                    rng.uniform(-3.0, 3.0))
    else:
        k = int(rng.integers(3, 8))
        angles = np.sort(rng.uniform(0.0, 2 * np.pi, k))
        verts = [(5.0 + a * math.cos(t), 5.0 + a * math.sin(t))
                 for a, t in zip(rng.uniform(0.3, 1.2, k), angles)]
    r = float(rng.uniform(0.05, 0.3))
    start = np.array([5.0, 5.0]) + rng.uniform(-3.0, 3.0, 2)
    aim = np.array(verts[rng.integers(len(verts))]) + rng.normal(0.0, 0.3, 2)
    if rng.random() < 0.4:   # along an edge's line, from past its corner (or just beside it)
        i = int(rng.integers(len(verts)))
        a, b = np.array(verts[i]), np.array(verts[(i + 1) % len(verts)])
        d = (b - a) / np.linalg.norm(b - a)
        start = b + d * rng.uniform(0.3, 1.5) + \
            rng.choice([0.0, 1e-17, 1e-12, r * 0.5]) * np.array([-d[1], d[0]])
        aim = a
    steps = int(rng.integers(20, 200))
    scale = rng.uniform(0.5, 2.5)
    path = np.array([start + (aim - start) * (k / steps) * scale for k in range(steps + 1)])
    return verts, r, path


def compare(seed: int, trials: int) -> tuple[int, int, int]:
    """(trials, begins seen, trials where never forgetting the id changes the answer)."""
    rng = np.random.default_rng(seed)
    begins = sensitive = 0
    for _ in range(trials):
        verts, r, path = random_case(rng)
        theirs, v = pymunk_contacts(verts, r, path)
        assert kernel_contacts(v, r, path) == theirs, (verts, r, path[0], path[-1])
        begins += sum(e[0] == "begin" for e in theirs)
        sensitive += kernel_contacts(v, r, path, keep_ids=True) != theirs
    return trials, begins, sensitive


@pytest.mark.parametrize("verts", [box(2.0, 1.0, 0.4, 0.6, 0.0), box(2.0, 1.0, 0.5, 0.3, 0.7),
                                   [(2.2, 0.2), (2.8, 0.5), (2.5, 1.2), (2.0, 0.9)]])
def test_faces_corners_and_edge_lines_of_one_polygon(verts):
    """Paths at every vertex of the polygon, head-on, beside it and along each edge's line."""
    theirs_all = []
    for i, corner in enumerate(verts):
        a, b = np.array(verts[i - 1]), np.array(corner)
        d = (b - a) / np.linalg.norm(b - a)
        starts = [b + 0.5 * d,                                  # along the edge's line
                  b + 0.5 * d + 0.1 * np.array([-d[1], d[0]]),   # grazing: r beside it
                  b + 0.5 * (b - np.mean(verts, axis=0))]        # at the corner
        for start in starts:
            path = np.array([start + (a - start) * k / 60 for k in range(61)])
            theirs, v = pymunk_contacts(verts, 0.1, path)
            assert kernel_contacts(v, 0.1, path) == theirs
            theirs_all += theirs
    assert sum(e[0] == "begin" for e in theirs_all) >= 2 * len(verts)


def test_random_polygons_and_paths_give_pymunks_contacts():
    trials, begins, sensitive = compare(seed=0, trials=150)
    assert begins > 80
    assert sensitive > 0   # a kernel that never forgot GJK's cached id would differ


@pytest.mark.slow
def test_many_random_polygons_and_paths_and_the_cached_id_matters():
    trials, begins, sensitive = compare(seed=1, trials=1500)
    assert begins > 800
    assert sensitive > 0   # a kernel that never forgot GJK's cached id would differ
