"""The fast lidar's uniform grid never loses a neighbour the reference sees.

Robots are placed by hand (bodies moved, shapes reindexed) where the grid is
most likely to go wrong: pairs exactly at, just inside and just beyond the
cut distance (a neighbour's far side at the end of the ray), straddling cell
boundaries, at negative coordinates and outside the arena, a swarm spread so
wide that the cells must grow, removed and static robots, one robot, no robot.
Every case is compared with :class:`SegmentQueryLidar` (pymunk's own query)
and with the distance worked out by hand.
"""

import math

import numpy as np
import pytest
from scenario_helpers import scenario

from swarmphys import Simulation
from swarmphys.sensing.lidar import CastLidar, SegmentQueryLidar

R, RANGE, RAYS = 0.1, 0.5, 8
REACH = R + RANGE
CUT = REACH + R   # farthest centre a ray can still meet
U = np.stack([np.cos(2 * np.pi * np.arange(RAYS) / RAYS),
              np.sin(2 * np.pi * np.arange(RAYS) / RAYS)], axis=1)


def world_with(count: int, walls: bool = False):
    """A world of ``count`` robots (8 rays, range 0.5 m), to be moved by :func:`place`."""
    grid = [[0.5 + 0.3 * (i % 10), 0.5 + 0.3 * (i // 10)] for i in range(count)]
    sim = Simulation(scenario(
        arena={"size": [4.0, max(4.0, 1.0 + 0.3 * (count // 10))], "walls": walls},
        robots={"count": count, "formation": {"type": "explicit", "positions": grid},
                "radius": R, "lidar": {"rays": RAYS, "range": RANGE}}), lidar="fast")
    return sim.world, sim.scenario.robots.lidar


def place(world, positions) -> None:
    for body, p in zip(world.bodies, np.asarray(positions, float)):
        body.position = tuple(p)
        world.space.reindex_shapes_for_body(body)
    world.invalidate()


def scan_both(world, spec, idx=None):
    idx = np.flatnonzero(world.in_world) if idx is None else np.asarray(idx, dtype=np.intp)
    pos = world.positions()[idx]
    ref = SegmentQueryLidar(spec, R).scan(world, idx, pos)
    fast = CastLidar(spec, R).scan(world, idx, pos)
    same = (ref == fast) | (np.isinf(ref) & np.isinf(fast))
    assert same.all(), f"{(~same).sum()} readings differ: {ref[~same][:3]} vs {fast[~same][:3]}"
    return fast


def pairs_at(origin, deltas, spacing=1.93):
    """Pairs (a, b), b at CUT − δ from a along ray j, over every δ and ray; pair k sits
    ``spacing`` m (≫ CUT, not a multiple of a cell) after pair k − 1, so the pairs fall
    at every phase of the grid's cells."""
    pts, cases = [], []
    k = 0
    for d in deltas:
        for j in range(RAYS):
            a = np.asarray(origin, float) + spacing * np.array([k % 8, k // 8])
            pts += [a, a + (CUT - d) * U[j]]
            cases.append((d, j))
            k += 1
    return np.array(pts), cases


DELTAS = [1e-3, 1e-7, 1e-10, 1e-13, 0.0, -1e-13, -1e-10, -1e-7]


@pytest.mark.parametrize("origin", [(0.31, 0.27), (-37.3, -12.9), (1e3 + 0.1, -2e3)])
def test_pairs_around_the_cut_distance(origin):
    pts, cases = pairs_at(origin, DELTAS)
    world, spec = world_with(len(pts))
    place(world, pts)
    got = scan_both(world, spec)
    for k, (d, j) in enumerate(cases):
        a_row, b_row = got[2 * k], got[2 * k + 1]
        back = (j + RAYS // 2) % RAYS
        if d >= 1e-10:   # the neighbour's far side is inside the ray: seen at RANGE − δ
            assert a_row[j] == pytest.approx(RANGE - d, abs=1e-9)
            assert b_row[back] == pytest.approx(RANGE - d, abs=1e-9)
        if d < -1e-12:   # beyond the ray's end: nothing
            assert np.isinf(a_row).all() and np.isinf(b_row).all()
        # no other ray reaches the neighbour this far away
        assert np.isinf(np.delete(a_row, j)).all() and np.isinf(np.delete(b_row, back)).all()


@pytest.mark.parametrize("axis", [0, 1])
def test_neighbour_just_inside_the_cut_at_every_phase_of_a_cell(axis):
    # pair i: a at 0.5 + i·CUT/200 along the axis (so the pairs take every position in a
    # cell of side ≥ CUT, wherever the grid starts), b CUT − 1 µm further; pairs 1 m apart
    # across. A grid whose cells were smaller than CUT would put some b two cells away.
    i = np.arange(200)
    a = np.stack([0.5 + i * CUT / 200, 1.0 * i], axis=1)
    b = a + [CUT - 1e-6, 0.0]
    pts = np.stack([a, b], axis=1).reshape(-1, 2)[:, ::1 if axis == 0 else -1]
    world, spec = world_with(len(pts))
    place(world, pts)
    got = scan_both(world, spec)
    ray = 0 if axis == 0 else 2
    np.testing.assert_allclose(got[0::2, ray], RANGE - 1e-6, atol=1e-9)
    np.testing.assert_allclose(got[1::2, ray + 4], RANGE - 1e-6, atol=1e-9)


def test_swarm_spread_over_many_cells_far_outside_the_arena():
    # a packed 20 × 20 block at negative coordinates, 0.27 m apart (every robot sees
    # neighbours, in every cell phase), plus one robot 50 km away so that the cells grow
    rng = np.random.default_rng(7)
    g = np.stack(np.meshgrid(np.arange(20), np.arange(20)), axis=-1).reshape(-1, 2)
    block = np.array([-8.0, -3.0]) + 0.27 * g + rng.uniform(-0.01, 0.01, g.shape)
    world, spec = world_with(len(block) + 1)
    place(world, np.vstack([block, [5e4, -5e4]]))
    got = scan_both(world, spec)
    assert np.isfinite(got[:-1]).sum() > 4 * len(block)
    assert np.isinf(got[-1]).all()
    # the same block without the far robot (cells of the smallest size) reads the same
    world2, _ = world_with(len(block))
    place(world2, block)
    np.testing.assert_array_equal(scan_both(world2, spec), got[:-1])


def test_removed_robots_are_never_hit_and_static_ones_are():
    # robot 0 sees 1 along +x (0.25 m) and 2 along +y (0.15 m)
    world, spec = world_with(3)
    place(world, [(1.0, 1.0), (1.45, 1.0), (1.0, 1.35)])
    before = scan_both(world, spec)
    assert before[0, 0] == pytest.approx(0.25, abs=1e-9)
    assert before[0, 2] == pytest.approx(0.15, abs=1e-9)
    world.stop_actuating(1)                 # crashed: a static obstacle, still seen
    assert scan_both(world, spec)[0, 0] == before[0, 0]
    world.remove(2)                         # vanished: NaN position, never hit
    assert np.isnan(world.positions()[2]).all()
    after = scan_both(world, spec)
    assert after.shape == (2, RAYS)
    assert after[0, 0] == before[0, 0] and np.isinf(after[0, 2])
    assert np.isinf(after[0, [1, 3, 4, 5, 6, 7]]).all()


def test_robots_not_scanning_are_still_seen_and_none_sees_itself():
    world, spec = world_with(3)
    place(world, [(1.0, 1.0), (1.45, 1.0), (1.0, 1.35)])
    got = scan_both(world, spec, idx=[2, 0])
    assert got[1, 0] == pytest.approx(0.25, abs=1e-9)   # robot 0 sees robot 1
    assert got[0, 6] == pytest.approx(0.15, abs=1e-9)   # robot 2 sees robot 0 along −y
    # robots at the very same centre: each ray starts inside the other, reads 0
    place(world, [(1.0, 1.0), (1.0, 1.0), (3.0, 3.0)])
    got = scan_both(world, spec)
    assert (got[:2] == 0.0).all() and np.isinf(got[2]).all()


def test_a_single_robot_and_an_empty_scan():
    world, spec = world_with(1, walls=True)
    place(world, [(0.35, 3.9)])
    got = scan_both(world, spec)
    assert got.shape == (1, RAYS)
    assert got[0, 4] == pytest.approx(0.35 - R, abs=1e-9)      # left border at x = 0
    assert got[0, 2] == pytest.approx(4.0 - 3.9 - R, abs=1e-9)  # top border at y = 4
    assert got[0, 3] == pytest.approx(0.1 * math.sqrt(2) - R, abs=1e-9)  # top, at 45°
    assert np.isinf(got[0, [0, 6, 7]]).all()
    assert scan_both(world, spec, idx=[]).shape == (0, RAYS)
    world.remove(0)
    assert scan_both(world, spec, idx=[]).shape == (0, RAYS)


def test_neighbours_grazing_a_ray():
    # a neighbour whose rim touches ray j (its centre r to the side of the ray's line,
    # give or take an ulp): whether pymunk calls it a hit is decided by rounding, so
    # the culling must leave it to the same arithmetic
    rng = np.random.default_rng(3)
    pts = []
    for k in range(240):
        a = np.array([-20.0, 7.0]) + 1.61 * np.array([k % 16, k // 16]) + rng.uniform(0, 0.1, 2)
        j = k % RAYS
        side = np.array([-U[j, 1], U[j, 0]]) * (1 if k % 2 else -1)
        pts += [a, a + rng.uniform(0.25, 0.6) * U[j] + R * (1 + rng.uniform(-3e-16, 3e-16)) * side]
    world, spec = world_with(len(pts))
    place(world, pts)
    got = scan_both(world, spec)
    grazed = np.isfinite(got[0::2]).sum()
    assert 0 < grazed < 240     # rounding goes both ways


def test_rays_start_at_the_positions_given_and_skip_the_scanner_by_index():
    # robot 0 scanning from (0.7, 1): its own circle at (1, 1) is skipped, robot 1 beyond
    # it is seen; robot 1 scanning from there sees robot 0; from far off the grid, nothing
    world, spec = world_with(2)
    place(world, [(1.0, 1.0), (1.3, 1.0)])
    starts = np.array([[0.7, 1.0], [0.7, 1.0], [-3e3, 2.0], [1e15, -1e15]])
    idx = np.array([0, 1, 0, 1])
    ref = SegmentQueryLidar(spec, R).scan(world, idx, starts)
    fast = CastLidar(spec, R).scan(world, idx, starts)
    np.testing.assert_array_equal(fast, ref)
    assert fast[0, 0] == pytest.approx(1.3 - 0.7 - 2 * R, abs=1e-9)
    assert fast[1, 0] == pytest.approx(1.0 - 0.7 - 2 * R, abs=1e-9)
    assert np.isinf(np.delete(fast[:2], 0, axis=1)).all() and np.isinf(fast[2:]).all()
