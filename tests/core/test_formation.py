"""Starting positions (robots.formation), worked out by hand."""

import numpy as np
import pytest
from scenario_helpers import scenario

from swarmphys import Simulation
from swarmphys.core.records.metrics import min_gap
from swarmphys.core.swarm.formation import formation_positions


def positions(formation, count, **robots):
    sc = scenario(robots={"count": count, "formation": formation, **robots},
                  arena={"size": [8.0, 6.0], "walls": False})
    return formation_positions(sc.robots, np.random.default_rng(0))


def test_grid_nine_is_the_papers_square_row_major_top_first():
    p = positions({"type": "grid", "center": [1.5, 3.0], "spacing": 0.4}, 9)
    want = [(x, y) for y in (3.4, 3.0, 2.6) for x in (1.1, 1.5, 1.9)]
    np.testing.assert_allclose(p, want, atol=1e-12)


def test_grid_of_five_fills_rows_of_three():
    p = positions({"type": "grid", "center": [2.0, 2.0], "spacing": 0.5}, 5)
    np.testing.assert_allclose(p, [(1.5, 2.25), (2.0, 2.25), (2.5, 2.25),
                                   (1.5, 1.75), (2.0, 1.75)], atol=1e-12)


def test_line_and_circle():
    p = positions({"type": "line", "start": [1.0, 1.0], "end": [2.0, 3.0]}, 3)
    np.testing.assert_allclose(p, [(1.0, 1.0), (1.5, 2.0), (2.0, 3.0)], atol=1e-12)
    p = positions({"type": "line", "start": [1.0, 1.0], "end": [2.0, 3.0]}, 1)
    np.testing.assert_allclose(p, [(1.5, 2.0)], atol=1e-12)
    p = positions({"type": "circle", "center": [3.0, 3.0], "radius": 1.0}, 4)
    np.testing.assert_allclose(p, [(4.0, 3.0), (3.0, 4.0), (2.0, 3.0), (3.0, 2.0)],
                               atol=1e-12)


def test_random_respects_region_and_separation_and_is_seeded():
    f = {"type": "random", "region": [[1.0, 1.0], [3.0, 2.0]], "min_separation": 0.1}
    p = positions(f, 20)
    assert ((p >= [1.0, 1.0]) & (p <= [3.0, 2.0])).all()
    assert min_gap(p, 0.1) >= 0.1 - 1e-12
    np.testing.assert_array_equal(p, positions(f, 20))


def test_jitter_is_bounded_and_seeded_per_run():
    f = {"type": "grid", "center": [2.0, 2.0], "spacing": 0.5, "jitter": 0.05}
    base = positions({**f, "jitter": 0.0}, 4)
    a = Simulation(scenario(robots={"count": 4, "formation": f}, seed=1,
                            arena={"size": [8.0, 6.0]})).positions
    b = Simulation(scenario(robots={"count": 4, "formation": f}, seed=1,
                            arena={"size": [8.0, 6.0]})).positions
    c = Simulation(scenario(robots={"count": 4, "formation": f}, seed=2,
                            arena={"size": [8.0, 6.0]})).positions
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    assert np.abs(a - base).max() <= 0.05 and np.abs(a - base).max() > 0


def test_lidar_noise_does_not_move_the_starts():
    f = {"type": "random", "region": [[1.0, 1.0], [3.0, 2.0]]}
    quiet = Simulation(scenario(robots={"count": 5, "formation": f}, seed=4,
                                arena={"size": [8.0, 6.0]})).positions
    noisy = Simulation(scenario(robots={"count": 5, "formation": f,
                                        "lidar": {"noise": 0.01, "dropout": 0.2}},
                                seed=4, arena={"size": [8.0, 6.0]})).positions
    np.testing.assert_array_equal(quiet, noisy)


@pytest.mark.parametrize("n", [2, 5, 150])
def test_min_gap_against_brute_force(n):
    p = np.random.default_rng(n).uniform(0, 10, size=(n, 2))
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    brute = d[np.triu_indices(n, 1)].min() - 0.2
    assert min_gap(p, 0.1) == pytest.approx(brute, abs=1e-12)
    assert min_gap(p[:1], 0.1) == float("inf")


@pytest.mark.parametrize("n", [9, 301])   # numpy's all-pairs pre-check, and cKDTree alone
def test_separation_check_at_the_touching_limit(n):
    from swarmphys.core.swarm.formation import check_separation
    from swarmphys.errors import ScenarioError

    r = 0.1
    line = np.column_stack([np.arange(n) * 2 * r, np.zeros(n)])   # touching: allowed
    check_separation(line, r)
    line[5, 0] -= 4e-9 * r                                       # 2e-9 r too close
    with pytest.raises(ScenarioError, match="robots 4 and 5 overlap"):
        check_separation(line, r)


# Positions of the random formation, pinned (sha256 of the (count, 2) float64 array,
# then the generator's next draw) from the all-pairs sampler of before the spatial
# hash: the hash must keep every draw and every position, bit for bit. The dense
# cases (100 in 2.35 × 2.35 m, 10,000 in 25 × 25 m) reject most draws.
RANDOM_PINS = [
    (0, 1, 0.1, [[0, 0], [1, 1]], 0.0,
     "1ac5475d8a5e1a447bc7d0705d81919c9e5365966b0f8dacb1ed9b622dfe1afe", 0.5436249914654229),
    (1, 50, 0.1, [[0, 0], [3, 2]], 0.05,
     "5f85843c408898df47df3bfe6cb5e66f73f5ca67ac5a633eedbc77bc11935207", 0.9471557892442384),
    (2, 200, 0.05, [[1, 1], [4, 3]], 0.0,
     "ef964f9d933761c59779f8b944bfb057a8632a8f1d950cb20781d90c3aa9ebc3", 0.6637879483867798),
    (3, 400, 0.1, [[0, 0], [6, 6]], 0.02,
     "96f9affd5ed2b68e9227c26615894eea70c1213f34647a96873f42a0e7092ee1", 0.08367478338025469),
    (7, 100, 0.1, [[0, 0], [2.6, 2.6]], 0.0,
     "5a1727a231c40e4443b605afd48c104411d43c30d3b1b5f806743b37e85b94cc", 0.7607214832047999),
    (11, 2000, 0.05, [[0, 0], [9, 9]], 0.01,
     "f87dd1c7d9eb9d0ea6e023632e6de4b70b883f378ac7e98bba445dd4abfad6ae", 0.06718098665436234),
    (5, 1500, 0.1, [[-3, -3], [12, 9]], 0.0,
     "fb9d37a281aefa955e1ef0d7c2ba0d8b6ad3c7e3cd9a3dd6c90d65f023f3a807", 0.4261436702913317),
    (8, 100, 0.1, [[0, 0], [2.4, 2.4]], 0.0,
     "15f1f58de6b1f464c37e0f95cd04a8adb83cd65225894fa338601628bc09fb3d", 0.06701586366712031),
    (9, 100, 0.1, [[0, 0], [2.35, 2.35]], 0.0,
     "ca1d7eb21faa0f7e5e8af779621cde374c3d53beeda0ed9ecb7beba773bee84d", 0.18433411574596303),
    (10, 60, 0.1, [[0, 0], [1.9, 1.9]], 0.0,
     "8fada0f9370a6b7f1a2148263fa2ecfa504cdec794b0c004c7318ca1f1fe9965", 0.7247417688867278),
    (12, 2500, 0.04, [[0, 0], [5.3, 5.3]], 0.0,
     "9eca0e9e0954b46cfda60cdecacbb180f5358cf7f1d5a5e01db3b7074100f799", 0.5386178847667593),
    (0, 10000, 0.1, [[0, 0], [25, 25]], 0.0,     # crowded: 326 s with the all-pairs sampler
     "ab20629fbe2744c1a59448748f89931d8122b5a63600e6485cf9cc07a4b0ffac", 0.09533353956146184),
    (0, 20000, 0.1, [[0, 0], [60, 60]], 0.0,     # 10.5 s with the all-pairs sampler
     "974f3d8cfe1c7e1fc56730aa45052eee037bb76701cec5112ae130166d542263", 0.8286902158458685),
]


def random_robots(count, radius, region, min_separation=0.0):
    return scenario(robots={"count": count, "radius": radius,
                            "formation": {"type": "random", "region": region,
                                          "min_separation": min_separation}},
                    arena={"size": [70.0, 70.0], "walls": False}).robots


@pytest.mark.parametrize("seed, n, r, region, sep, digest, next_draw", RANDOM_PINS)
def test_random_positions_and_draws_are_as_pinned(seed, n, r, region, sep, digest,
                                                  next_draw):
    import hashlib

    rng = np.random.default_rng(seed)
    p = formation_positions(random_robots(n, r, region, sep), rng)
    assert hashlib.sha256(p.tobytes()).hexdigest() == digest
    assert rng.uniform() == next_draw


def test_a_count_beyond_the_packing_bound_is_refused_before_any_draw():
    from swarmphys.errors import ScenarioError

    class NoDraws:
        def uniform(self, *a, **k):
            raise AssertionError("drew a position")

    # Oler: 2/√3 · 100 / 0.4² + 20 / 0.4 + 1 = 772.8 robots 0.4 m apart in 10 × 10 m
    with pytest.raises(ScenarioError, match="at most 772 fit"):
        formation_positions(random_robots(773, 0.2, [[0, 0], [10, 10]]), NoDraws())
    with pytest.raises(ScenarioError, match="at most 72669 fit"):
        formation_positions(random_robots(100_000, 0.1, [[0, 0], [50, 50]]), NoDraws())


def test_a_count_under_the_bound_that_random_draws_cannot_reach_spends_its_budget():
    from swarmphys.errors import ScenarioError

    # 300 robots 0.2 m apart in 4 × 4 m: 503 would fit hexagonally, random sequential
    # placement jams near 0.55 of the plane (≈ 230 here)
    with pytest.raises(ScenarioError, match="after 600000 tries"):
        formation_positions(random_robots(300, 0.1, [[0, 0], [4, 4]]),
                            np.random.default_rng(4))


def hexagonal_count(w, h, d):
    """Points of a hexagonal lattice of spacing d in a w × h box, rows along x."""
    rows = int(np.floor(h / (d * np.sqrt(3) / 2) + 1e-12)) + 1
    full = int(np.floor(w / d + 1e-12)) + 1
    shifted = int(np.floor((w - d / 2) / d + 1e-12)) + 1 if w >= d / 2 else 0
    return sum(full if k % 2 == 0 else shifted for k in range(rows))


@pytest.mark.parametrize("w, h, d", [(1, 1, 0.2), (10, 10, 0.4), (4, 0.1, 0.2), (2.35, 2.35, 0.2),
                                     (0.1, 0.1, 1.0), (98, 98, 0.2), (3, 7, 0.35)])
def test_the_bound_holds_every_hexagonal_packing_and_is_tight_for_large_regions(w, h, d):
    from swarmphys.core.swarm.formation import max_fit

    hexa = max(hexagonal_count(w, h, d), hexagonal_count(h, w, d))
    assert max_fit(w, h, d) >= hexa
    if w * h / d**2 > 1e4:
        assert max_fit(w, h, d) <= 1.02 * hexa


def test_the_dense_pins_drop_draws_in_dead_cells_and_the_dead_cells_are_dead(monkeypatch):
    """The crowded end of the sampler drops draws that fall in fine cells wholly within
    reach of one kept centre without testing them; every point of such a cell is
    closer than the distance to that centre (checked at the cells' corners and
    centres, by brute force against every kept centre)."""
    from swarmphys.core.swarm import formation

    grids = []
    real = formation._CellGrid.cover

    def cover(self, kept):
        real(self, kept)
        grids.append((self, kept))

    monkeypatch.setattr(formation._CellGrid, "cover", cover)
    seed, n, r, region, sep, digest, _ = RANDOM_PINS[8]         # 100 in 2.35 × 2.35 m
    p = formation_positions(random_robots(n, r, region, sep), np.random.default_rng(seed))
    grid = grids[-1][0]
    assert grid.dead is not None and grid.dead.mean() > 0.5
    cells = np.argwhere(grid.dead)
    need = 2 * r + sep
    for corner in ((0, 0), (0, 1), (1, 0), (1, 1), (0.5, 0.5)):
        pts = grid.lo + (cells + corner) * grid.fine
        d = np.hypot(*(pts[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        assert (d.min(axis=1) < need).all()
