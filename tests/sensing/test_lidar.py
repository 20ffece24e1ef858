"""Lidar readings against geometry worked out by hand (SPEC §1.2).

Every lidar in the registry is checked, so a faster implementation must give
the reference's numbers. Robots have radius 0.1 m, 12 rays 30° apart, range
0.5 m from the surface (so a ray reaches 0.6 m from the centre).

The fast lidar reads exactly what the reference segment-query lidar reads,
and a run's report does not depend on which of the two is used.

The fast lidar's uniform grid never loses a neighbour the reference sees.

Robots are placed by hand (bodies moved, shapes reindexed) where the grid is
most likely to go wrong: pairs exactly at, just inside and just beyond the
cut distance (a neighbour's far side at the end of the ray), straddling cell
boundaries, at negative coordinates and outside the arena, a swarm spread so
wide that the cells must grow, removed and static robots, one robot, no robot.
Every case is compared with :class:`SegmentQueryLidar` (pymunk's own query)
and with the distance worked out by hand."""

import math
from pathlib import Path

import numpy as np
import pytest
from scenario_helpers import explicit, merge, scenario

from swarmphys import Simulation, load_scenario, scenario_from_data
from swarmphys.core.physics.world import build_world
from swarmphys.output.report import TIMING_FIELDS, build_report
from swarmphys.sensing.lidar import LIDARS, CastLidar, SegmentQueryLidar, add_noise
from swarmphys.spec.scenario import Lidar
from swarmphys.spec.seeding import generator

R = 0.1
lidars = pytest.mark.parametrize("lidar", sorted(LIDARS))


def readings(sim: Simulation) -> np.ndarray:
    """Exact readings of every robot at its current position, as the step computes them."""
    idx = np.flatnonzero(sim.active)
    return sim.sense(idx, sim.world.positions()[idx])


def build(lidar: str, robots: dict, obstacles=(), **extra) -> Simulation:
    return Simulation(scenario(robots=robots, obstacles=list(obstacles), **extra), lidar=lidar)


def test_ray_angles_start_along_x_and_are_evenly_spaced():
    np.testing.assert_allclose(np.degrees(Lidar(rays=12).ray_angles()), np.arange(0, 360, 30))
    np.testing.assert_allclose(np.degrees(Lidar(rays=4).ray_angles()), [0, 90, 180, 270])
    for rays in (1, 7, 12, 360):  # the default field of view: the angles of 2πj / rays
        assert Lidar(rays=rays).ray_angles().tobytes() == \
            (2 * np.pi * np.arange(rays) / rays).tobytes()


@lidars
def test_robot_between_wall_and_circle(lidar):
    # wall face at x = 0.5 + 0.05 = 0.55; circle surface at x = 1.5 - 0.2 = 1.3
    sim = build(lidar, explicit((1.0, 1.0)), [
        {"type": "wall", "points": [[0.5, 0.0], [0.5, 2.0]], "thickness": 0.1},
        {"type": "circle", "center": [1.5, 1.0], "radius": 0.2}])
    r = readings(sim)[0]
    expected = np.full(12, np.inf)
    expected[0] = 1.3 - 1.0 - R                      # 0.2 to the circle along +x
    expected[6] = 1.0 - 0.55 - R                     # 0.35 to the wall along −x
    # rays at 150° and 210° meet the wall face 0.45 / cos 30° from the centre
    expected[5] = expected[7] = 0.45 / math.cos(math.radians(30)) - R
    # ray 1 (30°) passes 0.5 sin 30° = 0.25 m from the circle's centre > 0.2: a miss;
    # rays at 120°/240° would meet the wall 0.9 m away, beyond 0.6: none
    np.testing.assert_allclose(r[np.isfinite(expected)], expected[np.isfinite(expected)],
                               rtol=0, atol=1e-9)
    assert np.array_equal(np.isinf(r), np.isinf(expected))


@lidars
def test_arena_border_is_seen_at_its_inner_face(lidar):
    sim = build(lidar, explicit((0.3, 1.7)), arena={"size": [4.0, 2.0], "walls": True})
    r = readings(sim)[0]
    assert r[6] == pytest.approx(0.3 - R, abs=1e-9)    # left border at x = 0
    assert r[3] == pytest.approx(2.0 - 1.7 - R, abs=1e-9)  # top border at y = 2
    assert r[0] == np.inf and r[9] == np.inf


@lidars
def test_polygon_face_and_corner(lidar):
    # triangle with a vertical face at x = 1.4 (y 0.8..1.2) and its apex at (1.8, 1.0);
    # the 30° ray reaches x = 1.4 at y = 1 + 0.4 tan 30° = 1.231, above the triangle
    sim = build(lidar, explicit((1.0, 1.0)), [{"type": "polygon", "points": [
        [1.4, 0.8], [1.8, 1.0], [1.4, 1.2]]}])
    r = readings(sim)[0]
    assert r[0] == pytest.approx(1.4 - 1.0 - R, abs=1e-9)
    assert np.isinf(np.delete(r, 0)).all()


@lidars
def test_shape_between_two_rays_is_missed(lidar):
    # a circle of radius 0.05 at 15°, 0.4 m from the centre (well within range):
    # its centre is 0.4 sin 15° = 0.104 m from rays 0 and 1, more than its radius
    c = (1.0 + 0.4 * math.cos(math.radians(15)), 1.0 + 0.4 * math.sin(math.radians(15)))
    sim = build(lidar, explicit((1.0, 1.0)), [{"type": "circle", "center": list(c),
                                                "radius": 0.05}])
    assert np.all(np.isinf(readings(sim)))
    # the same circle rotated onto ray 1 (30°) is seen at 0.4 − 0.05 − 0.1
    c = (1.0 + 0.4 * math.cos(math.radians(30)), 1.0 + 0.4 * math.sin(math.radians(30)))
    sim = build(lidar, explicit((1.0, 1.0)), [{"type": "circle", "center": list(c),
                                                "radius": 0.05}])
    r = readings(sim)[0]
    assert r[1] == pytest.approx(0.25, abs=1e-9)
    assert np.isinf(np.delete(r, 1)).all()


@lidars
def test_own_shape_is_never_hit(lidar):
    # rays start at the centre, inside the robot's own circle
    sim = build(lidar, explicit((1.0, 1.0)))
    assert np.all(np.isinf(readings(sim)))


@lidars
def test_neighbour_robot_reads_the_gap(lidar):
    sim = build(lidar, explicit((1.0, 1.0), (1.35, 1.0), (1.0, 1.45)))
    r = readings(sim)
    assert r[0, 0] == pytest.approx(0.15, abs=1e-9)    # robot 1 along +x
    assert r[1, 6] == pytest.approx(0.15, abs=1e-9)    # robot 0 along −x
    assert r[0, 3] == pytest.approx(0.25, abs=1e-9)    # robot 2 along +y
    assert r[2, 9] == pytest.approx(0.25, abs=1e-9)
    # robot 1 → robot 2 is (−0.35, 0.45): ray 4 (120°) passes within 0.078 m of robot 2's
    # centre and cuts its circle; ray 5 (150°) passes 0.21 m away and misses
    u = np.array([math.cos(math.radians(120)), math.sin(math.radians(120))])
    rel = np.array([-0.35, 0.45])
    along = rel @ u
    chord = math.sqrt(R**2 - (rel @ rel - along**2))
    assert r[1, 4] == pytest.approx(along - chord - R, abs=1e-9)
    assert np.isinf(r[1, 5])


@lidars
def test_touching_robots_read_zero_and_the_target_is_not_seen(lidar):
    # two robots pulled into each other end up pressed together (overlap = collision slop):
    # the neighbour's surface is inside the robot's own circle, so the reading is 0;
    # the target region around them is not a shape
    sim = Simulation(scenario(
        robots=explicit((1.0, 1.0), (1.5, 1.0)),
        behaviors={"keep_distance": {"weight": 1.0, "gain": 100.0, "distance": 0.001}},
        target={"center": [1.25, 1.0], "radius": 0.05, "on_arrival": "continue"}),
        lidar=lidar)
    for _ in range(15):
        sim.step()
    p = sim.world.positions()
    d = np.hypot(*(p[1] - p[0]))
    assert d < 2 * R
    r = readings(sim)
    assert r[0, 0] == 0.0 and r[1, 6] == 0.0
    # the ±30° rays graze the neighbour: t = d cos 30° − sqrt(d² cos² 30° − (d² − R²))
    b = d * math.cos(math.radians(30))
    graze = b - math.sqrt(b * b - (d * d - R * R)) - R
    for row, rays in ((0, [1, 11]), (1, [5, 7])):
        np.testing.assert_allclose(r[row, rays], graze, atol=1e-6)
    assert np.isinf(r[:, [2, 3, 4, 8, 9, 10]]).all()


@lidars
def test_shape_beyond_range_reads_none(lidar):
    # circle surface at 1.0 + 0.1 + 0.5 + 0.01 from nothing: 0.01 m beyond the range
    sim = build(lidar, explicit((1.0, 1.0)), [{"type": "circle", "center": [1.81, 1.0],
                                                "radius": 0.2}])
    assert np.all(np.isinf(readings(sim)))
    sim = build(lidar, explicit((1.0, 1.0)), [{"type": "circle", "center": [1.79, 1.0],
                                                "radius": 0.2}])
    assert readings(sim)[0, 0] == pytest.approx(0.49, abs=1e-9)


@lidars
def test_only_active_robots_are_scanned_but_inactive_ones_are_seen(lidar):
    sim = build(lidar, explicit((1.0, 1.0), (1.35, 1.0)),
                faults=[{"step": 0, "robot": 1, "kind": "fail"}])
    sim.step()
    assert sim.readings[0, 0] == pytest.approx(0.15, abs=1e-9)
    assert np.all(np.isinf(sim.readings[1]))        # a failed robot does not sense


# --- noise and dropout -----------------------------------------------------------


def noisy_readings(seed: int, **lidar) -> np.ndarray:
    data = {"robots": explicit((1.0, 1.0), lidar={"rays": 12, "range": 0.5, **lidar}),
            "obstacles": [{"type": "wall", "points": [[0.5, 0.0], [0.5, 2.0]],
                           "thickness": 0.1},
                          {"type": "circle", "center": [1.5, 1.0], "radius": 0.2}],
            "seed": seed}
    sim = Simulation(scenario(**data))
    return np.stack([readings(sim)[0] for _ in range(5)])


def test_noise_is_seeded_and_only_on_hits():
    a, b, c = noisy_readings(3, noise=0.01), noisy_readings(3, noise=0.01), \
        noisy_readings(4, noise=0.01)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    exact = noisy_readings(3)
    hit = np.isfinite(exact)
    assert np.array_equal(np.isfinite(a), hit)       # σ = 1 cm keeps 0.2..0.42 in range
    assert not np.array_equal(a[hit], exact[hit])
    assert np.max(np.abs(a[hit] - exact[hit])) < 0.06  # 6 σ
    # successive scans draw fresh noise
    assert not np.array_equal(a[0], a[1])


def test_dropout_is_seeded():
    a, b = noisy_readings(5, dropout=0.5), noisy_readings(5, dropout=0.5)
    assert np.array_equal(a, b)
    exact = noisy_readings(5)
    kept = np.isfinite(a)
    np.testing.assert_array_equal(a[kept], exact[kept])   # dropout alone adds no noise
    assert kept.sum() < np.isfinite(exact).sum()


def test_dropout_one_loses_every_reading():
    assert np.all(np.isinf(noisy_readings(1, dropout=1.0)))


def test_add_noise_by_hand():
    spec = Lidar(rays=4, range=0.5, noise=0.1)
    exact = np.array([[0.2, np.inf, 0.45, 0.0]])
    rng_draws = np.random.default_rng(9).normal(0.0, 0.1, size=(1, 4))
    out = add_noise(exact, spec, np.random.default_rng(9))
    want = np.maximum(exact + rng_draws, 0.0)
    want[~np.isfinite(exact)] = np.inf
    want[want > 0.5] = np.inf
    np.testing.assert_array_equal(out, want)


def test_noiseless_lidar_draws_nothing():
    rng = np.random.default_rng(2)
    state = rng.bit_generator.state
    exact = np.array([[0.2, np.inf]])
    out = add_noise(exact, Lidar(rays=2, range=0.5), rng)
    assert np.array_equal(out, exact)
    assert rng.bit_generator.state == state


def test_scenario_merge_helper_keeps_base():
    # guards the helper the other tests rely on
    assert merge({"a": {"b": 1, "c": 2}}, {"a": {"b": 3}}) == {"a": {"b": 3, "c": 2}}


# --- against an independent ray–circle computation ------------------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def analytic(center, circles, rays, reach):
    """First-hit distance from the robot's surface along each ray, by the quadratic
    |c + t u − o|² = ρ² for every circle (o, ρ); inf beyond ``reach`` − R. Also a mask of
    rays whose outcome is decided by rounding (near-tangent, or a hit right at the range)."""
    out = np.full(rays, np.inf)
    marginal = np.zeros(rays, dtype=bool)
    for j in range(rays):
        u = np.array([math.cos(2 * math.pi * j / rays), math.sin(2 * math.pi * j / rays)])
        for (ox, oy), rho in circles:
            rel = np.array([ox, oy]) - center
            b = rel @ u
            disc = b * b - (rel @ rel - rho * rho)
            if abs(disc) < 1e-9:
                marginal[j] = True
            if disc < 0:
                continue
            t = b - math.sqrt(disc)
            if abs(t - reach) < 1e-7:
                marginal[j] = True
            if 0 <= t <= reach:
                out[j] = min(out[j], t - R)
    return out, marginal


circle = st.tuples(st.floats(0.3, 1.7), st.floats(0.3, 1.7), st.floats(0.02, 0.3))


@lidars
@settings(max_examples=60, deadline=None, derandomize=True)
@given(circles=st.lists(circle, min_size=1, max_size=5), rays=st.sampled_from([4, 7, 12, 36]))
def test_readings_match_ray_circle_geometry(lidar, circles, rays):
    center = np.array([1.0, 1.0])
    # keep obstacles clear of the robot (the loader refuses overlaps) and of exact grazing
    circles = [((x, y), rho) for x, y, rho in circles if math.hypot(x - 1, y - 1) > rho + R + 1e-3]
    sim = Simulation(scenario(robots=explicit((1.0, 1.0), lidar={"rays": rays, "range": 0.5}),
                              obstacles=[{"type": "circle", "center": list(c), "radius": rho}
                                         for c, rho in circles]), lidar=lidar)
    got = readings(sim)[0]
    want, marginal = analytic(center, circles, rays, R + 0.5)
    for j in np.flatnonzero(~marginal):
        assert got[j] == pytest.approx(want[j], abs=1e-9), (j, circles)


SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def both_readings(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    spec, r = sim.scenario.robots.lidar, sim.scenario.robots.radius
    idx = np.flatnonzero(sim.active)
    pos = sim.world.positions()[idx]
    return (SegmentQueryLidar(spec, r).scan(sim.world, idx, pos),
            CastLidar(spec, r).scan(sim.world, idx, pos))


def assert_identical(ref: np.ndarray, fast: np.ndarray) -> None:
    assert ref.shape == fast.shape
    same = (ref == fast) | (np.isinf(ref) & np.isinf(fast))
    assert same.all(), f"{(~same).sum()} readings differ: {ref[~same][:3]} vs {fast[~same][:3]}"


@pytest.mark.slow
@pytest.mark.parametrize("name, steps, every", [
    ("square9", 600, 50), ("corridor", 600, 50), ("crowd100", 240, 40), ("crowd1000", 20, 10)])
def test_shipped_scenarios_read_the_same(name, steps, every):
    sim = Simulation(load_scenario(SCENARIOS / f"{name}.yaml", [f"max_steps={steps}"]),
                     lidar="fast")
    checked = 0
    while True:
        if sim.steps % every == 0:
            ref, fast = both_readings(sim)
            assert_identical(ref, fast)
            checked += np.isfinite(ref).sum()
        if not sim.step():
            break
    assert checked > 0


@pytest.mark.slow
def test_crowd10000_reads_the_same_at_the_start():
    sim = Simulation(load_scenario(SCENARIOS / "crowd10000.yaml"), lidar="fast")
    sim.step()
    ref, fast = both_readings(sim)
    assert_identical(ref, fast)
    assert np.isfinite(ref).sum() > 10000      # the packed grid sees its neighbours


def random_world(seed: int, count: int) -> dict:
    """Robots scattered on the left, heading through random circles, boxes, polygons and
    walls of every thickness on the right."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(8):
        x, y = rng.uniform(3.8, 6.5), rng.uniform(1.0, 5.0)
        kind = rng.integers(4)
        if kind == 0:
            obstacles.append({"type": "circle", "center": [x, y],
                              "radius": float(rng.uniform(0.1, 0.6))})
        elif kind == 1:
            obstacles.append({"type": "box", "center": [x, y],
                              "size": [float(rng.uniform(0.1, 1)), float(rng.uniform(0.1, 1))],
                              "angle": float(rng.uniform(0, 3))})
        elif kind == 2:
            ang = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 7))))
            rad = rng.uniform(0.2, 0.6)
            obstacles.append({"type": "polygon", "points": [
                [x + rad * np.cos(a), y + rad * np.sin(a)] for a in ang]})
        else:
            pts = [[x, y]] + [[x + float(rng.uniform(-1, 1)), y + float(rng.uniform(-1, 1))]
                              for _ in range(int(rng.integers(1, 3)))]
            obstacles.append({"type": "wall", "points": pts,
                              "thickness": float(rng.choice([0.001, 0.02, 0.1]))})
    return {"arena": {"size": [8.0, 6.0], "walls": True},
            "robots": {"count": count,
                       "formation": {"type": "random", "region": [[0.2, 0.2], [2.6, 5.8]],
                                     "min_separation": 0.05},
                       "radius": 0.1, "lidar": {"rays": int(rng.choice([4, 7, 12, 36])),
                                                "range": float(rng.uniform(0.2, 1.5))}},
            "obstacles": obstacles, "seed": seed, "max_steps": 60,
            "target": {"center": [7.0, 3.0], "radius": 0.5, "on_arrival": "stop"},
            "behaviors": {"move_to_goal": {"weight": 1.0}, "avoid_collision": {"weight": 0.5}},
            "collisions": {"crash_speed": 0.4}}


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))
def test_random_worlds_read_the_same(seed):
    count = int(np.random.default_rng(seed).integers(5, 120))
    sim = Simulation(scenario(**random_world(seed, count)), lidar="fast")
    while True:
        ref, fast = both_readings(sim)
        assert_identical(ref, fast)
        if not sim.step():
            break


def test_robots_with_nothing_in_reach_cast_no_ray():
    # one robot alone in a walled-off-free arena: no candidate at all, all readings none
    sim = Simulation(scenario(), lidar="fast")
    ref, fast = both_readings(sim)
    assert np.isinf(fast).all() and np.isinf(ref).all()


def comparable(sim: Simulation) -> dict:
    rep = build_report(sim)
    for k in (*TIMING_FIELDS, "lidar", "step_path"):   # how it ran, not what happened
        rep.pop(k)
    rep["events"] = [vars(e) for e in sim.collisions.events]
    rep["final_positions"] = [[None if np.isnan(v) else v for v in row]
                              for row in sim.world.positions().tolist()]
    return rep


@pytest.mark.slow
@pytest.mark.parametrize("name, overrides", [
    ("square9", ["max_steps=1200"]),
    ("square9", ["behaviors.avoid_collision.weight=6", "behaviors.move_to_goal.weight=3",
                 "collisions.crash_speed=0.3", "max_steps=800"]),
    ("square9", ["target.on_arrival=stop", "behaviors.move_to_goal.weight=1",
                 "max_steps=800"]),
    ("corridor", ["max_steps=900"]),
])
def test_report_is_the_same_whichever_lidar(name, overrides):
    sc = load_scenario(SCENARIOS / f"{name}.yaml", overrides)
    ref = comparable(Simulation(sc, lidar="segment").run())
    fast = comparable(Simulation(sc, lidar="fast").run())
    assert ref == fast


@pytest.mark.parametrize("seed", [100, 101, 102])
def test_random_world_report_is_the_same_whichever_lidar(seed):
    sc = scenario(**random_world(seed, 40))
    ref = comparable(Simulation(sc, lidar="segment").run())
    fast = comparable(Simulation(sc, lidar="fast").run())
    assert ref["collisions_total"]["events"] > 0 or ref["robots"]["arrived"] > 0
    assert ref == fast


R, RANGE, RAYS = 0.1, 0.5, 8
REACH = R + RANGE
CUT = REACH + R   # farthest centre a ray can still meet
U = np.stack([np.cos(2 * np.pi * np.arange(RAYS) / RAYS),
              np.sin(2 * np.pi * np.arange(RAYS) / RAYS)], axis=1)


def world_with(count: int, walls: bool = False):
    """A world of ``count`` robots (8 rays, range 0.5 m), to be moved by :func:`place`."""
    grid = [[0.5 + 0.3 * (i % 10), 0.5 + 0.3 * (i // 10)] for i in range(count)]
    sc = scenario(
        arena={"size": [4.0, max(4.0, 1.0 + 0.3 * (count // 10))], "walls": walls},
        robots={"count": count, "formation": {"type": "explicit", "positions": grid},
                "radius": R, "lidar": {"rays": RAYS, "range": RANGE}})
    # a world of its own (a Simulation's refuses World.remove)
    return build_world(sc, generator(sc.seed, "formation")), sc.robots.lidar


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


@pytest.mark.slow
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


# --- robot frame and field of view (robots.lidar.frame, angle_start, angle_end) -------


def turn(sim: Simulation, i: int, heading: float) -> None:
    """Point robot ``i``'s body at ``heading`` rad (as a drive or a contact would)."""
    body = sim.world.bodies[i]
    body.angle = heading
    sim.world.space.reindex_shapes_for_body(body)
    sim.world.invalidate()


def frame_readings(sim: Simulation) -> np.ndarray:
    idx = np.flatnonzero(sim.active)
    return sim.sense(idx, sim.world.positions()[idx])


# a wall whose face is at x = 1.45 (0.35 from the surface of a robot at (1, 1)) and a
# circle whose surface is at y = 1.3 (0.2 from it); range 0.5 reaches neither elsewhere
WALL_AND_CIRCLE = [{"type": "wall", "points": [[1.5, 0.0], [1.5, 2.0]], "thickness": 0.1},
                   {"type": "circle", "center": [1.0, 1.4], "radius": 0.1}]


@lidars
def test_robot_frame_lidar_turns_with_its_robot(lidar):
    sim = build(lidar, explicit((1.0, 1.0), lidar={"rays": 4, "range": 0.5,
                                                   "frame": "robot"}), WALL_AND_CIRCLE)
    # heading 0°: rays along +x, +y, −x, −y of the world
    np.testing.assert_allclose(frame_readings(sim)[0], [0.35, 0.2, np.inf, np.inf], atol=1e-9)
    turn(sim, 0, math.pi / 2)
    # heading 90°: ray 0 along +y (the circle), ray 3 (270° from the heading) along +x
    np.testing.assert_allclose(frame_readings(sim)[0], [0.2, np.inf, np.inf, 0.35], atol=1e-9)
    turn(sim, 0, math.pi)
    np.testing.assert_allclose(frame_readings(sim)[0], [np.inf, np.inf, 0.35, 0.2], atol=1e-9)


@lidars
def test_world_frame_lidar_ignores_the_heading(lidar):
    sim = build(lidar, explicit((1.0, 1.0), lidar={"rays": 12, "range": 0.5}), WALL_AND_CIRCLE)
    before = frame_readings(sim)
    turn(sim, 0, 1.234)
    assert frame_readings(sim).tobytes() == before.tobytes()
    assert sim.lidar_headings(np.array([0])) is None


@lidars
def test_robot_frame_at_heading_zero_reads_the_world_frame_bit_for_bit(lidar):
    world = build(lidar, explicit((1.0, 1.0), (1.3, 0.8)), WALL_AND_CIRCLE)
    robot = build(lidar, explicit((1.0, 1.0), (1.3, 0.8),
                                  lidar={"rays": 12, "range": 0.5, "frame": "robot"}),
                  WALL_AND_CIRCLE)
    assert robot.lidar_headings(np.array([0, 1])).tolist() == [0.0, 0.0]
    assert frame_readings(robot).tobytes() == frame_readings(world).tobytes()
    assert np.isfinite(frame_readings(world)).sum() >= 4


@lidars
def test_front_half_lidar_does_not_see_behind(lidar):
    # 7 rays over [−90°, 90°] from the heading, both edges included: 30° apart
    front = {"rays": 7, "range": 0.5, "frame": "robot",
             "angle_start": -math.pi / 2, "angle_end": math.pi / 2}
    behind = [{"type": "circle", "center": [0.7, 1.0], "radius": 0.1}]  # surface 0.1 behind
    sim = build(lidar, explicit((1.0, 1.0), lidar=front), behind)
    np.testing.assert_allclose(np.degrees(sim.lidar.angles), [-90, -60, -30, 0, 30, 60, 90])
    assert np.isinf(frame_readings(sim)).all()           # heading +x: the circle is behind
    turn(sim, 0, math.pi)                                 # heading −x: straight ahead
    r = frame_readings(sim)[0]
    assert r[3] == pytest.approx(0.1, abs=1e-9)
    assert np.isinf(np.delete(r, 3)).all()
    turn(sim, 0, math.pi / 2)                             # heading +y: on the left edge
    r = frame_readings(sim)[0]
    assert r[6] == pytest.approx(0.1, abs=1e-9)          # the +90° edge ray points at −x
    assert np.isinf(np.delete(r, 6)).all()
    turn(sim, 0, -math.pi / 2)                            # heading −y: on the right edge
    r = frame_readings(sim)[0]
    assert r[0] == pytest.approx(0.1, abs=1e-9)          # the −90° edge ray points at −x
    assert np.isinf(np.delete(r, 0)).all()


@lidars
@pytest.mark.parametrize("rays, start, end, expected_deg", [
    (3, -math.pi / 4, math.pi / 4, [-45, 0, 45]),
    (1, -math.pi / 4, math.pi / 4, [0]),                 # one ray: the middle of the field
    (5, 0.0, 2 * math.pi, [0, 72, 144, 216, 288]),       # a full circle: no ray at 360°
    (4, -3.1416, 3.1416, [-180, -90, 0, 90]),            # 2π within 1e-4: a full circle
])
def test_any_ray_count_spreads_over_the_field_of_view(lidar, rays, start, end, expected_deg):
    spec = {"rays": rays, "range": 1.0, "frame": "robot", "angle_start": start,
            "angle_end": end}
    sim = build(lidar, explicit((1.0, 1.0), lidar=spec), WALL_AND_CIRCLE[:1])
    np.testing.assert_allclose(np.degrees(sim.lidar.angles), expected_deg, atol=1e-3)
    ang = sim.lidar.angles
    r = frame_readings(sim)[0]
    # the wall face 0.45 m ahead in x is met at 0.45 / cos φ from the centre, if within 1.1
    dist = np.where(np.cos(ang) > 0, 0.45 / np.maximum(np.cos(ang), 1e-12), np.inf)
    expected = np.where(dist <= 1.1, dist - R, np.inf)
    assert np.array_equal(np.isinf(r), np.isinf(expected))
    np.testing.assert_allclose(r[np.isfinite(r)], expected[np.isfinite(r)], atol=1e-9)


def test_field_of_view_keys_stay_out_of_the_hash_at_their_default():
    plain = scenario()
    explicit_default = scenario(robots={"lidar": {"rays": 12, "range": 0.5, "frame": "world",
                                                  "angle_start": 0.0,
                                                  "angle_end": 2 * math.pi}})
    assert explicit_default.digest() == plain.digest()
    assert "frame" not in plain.to_data()["robots"]["lidar"]
    turned = scenario(robots={"lidar": {"rays": 12, "range": 0.5, "frame": "robot"}})
    assert turned.digest() != plain.digest()
    assert turned.to_data()["robots"]["lidar"]["frame"] == "robot"
    assert scenario_from_data(turned.to_data()) == turned


@pytest.mark.parametrize("seed", range(4))
def test_random_worlds_read_the_same_in_the_robot_frame(seed):
    """Robots spun by their contacts (their bodies turn) and a random field of view:
    the fast lidar still reads what pymunk's queries read, ray for ray."""
    rng = np.random.default_rng(1000 + seed)
    data = random_world(seed, int(rng.integers(5, 60)))
    start = float(rng.uniform(-math.pi, math.pi))
    data["robots"]["lidar"].update(frame="robot", angle_start=start,
                                   angle_end=start + float(rng.uniform(0.5, 2 * math.pi)))
    sim = Simulation(scenario(**data), lidar="fast")
    turned = 0
    while True:
        idx = np.flatnonzero(sim.active)
        pos, heads = sim.world.positions()[idx], sim.lidar_headings(idx)
        spec, r = sim.scenario.robots.lidar, sim.scenario.robots.radius
        assert_identical(SegmentQueryLidar(spec, r).scan(sim.world, idx, pos, heads),
                         CastLidar(spec, r).scan(sim.world, idx, pos, heads))
        turned += int(np.count_nonzero(heads))
        if not sim.step():
            break
    assert turned > 0
