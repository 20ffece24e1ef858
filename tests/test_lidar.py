"""Lidar readings against geometry worked out by hand (SPEC §1.2).

Every lidar in the registry is checked, so a faster implementation must give
the reference's numbers. Robots have radius 0.1 m, 12 rays 30° apart, range
0.5 m from the surface (so a ray reaches 0.6 m from the centre).
"""

import math

import numpy as np
import pytest
from scenario_helpers import explicit, merge, scenario

from swarmphys import Simulation
from swarmphys.sensing.lidar import LIDARS, add_noise, ray_angles
from swarmphys.spec.scenario import Lidar

R = 0.1
lidars = pytest.mark.parametrize("lidar", sorted(LIDARS))


def readings(sim: Simulation) -> np.ndarray:
    """Exact readings of every robot at its current position, as the step computes them."""
    idx = np.flatnonzero(sim.active)
    return sim.sense(idx, sim.world.positions()[idx])


def build(lidar: str, robots: dict, obstacles=(), **extra) -> Simulation:
    return Simulation(scenario(robots=robots, obstacles=list(obstacles), **extra), lidar=lidar)


def test_ray_angles_start_along_x_and_are_evenly_spaced():
    np.testing.assert_allclose(np.degrees(ray_angles(12)), np.arange(0, 360, 30))
    np.testing.assert_allclose(np.degrees(ray_angles(4)), [0, 90, 180, 270])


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
