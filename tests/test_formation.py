"""Starting positions (robots.formation), worked out by hand."""

import numpy as np
import pytest
from scenario_helpers import scenario

from swarmphys import Simulation
from swarmphys.core.formation import formation_positions
from swarmphys.core.metrics import min_gap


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
    from swarmphys.core.formation import check_separation
    from swarmphys.errors import ScenarioError

    r = 0.1
    line = np.column_stack([np.arange(n) * 2 * r, np.zeros(n)])   # touching: allowed
    check_separation(line, r)
    line[5, 0] -= 4e-9 * r                                       # 2e-9 r too close
    with pytest.raises(ScenarioError, match="robots 4 and 5 overlap"):
        check_separation(line, r)
