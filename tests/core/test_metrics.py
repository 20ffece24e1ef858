"""The minimum robot gap: every path (all pairs, grid cells, k-d tree) returns the
brute-force minimum over all pairs, bit for bit."""

import numpy as np
import pytest

from swarmphys.core.records.metrics import PAIRWISE_MAX, Metrics, min_gap


def brute(p: np.ndarray, radius: float) -> float:
    d = p[:, None, :] - p[None, :, :]
    d2 = d[..., 0] ** 2 + d[..., 1] ** 2
    d2[np.diag_indices(len(p))] = np.inf
    return float(np.sqrt(d2.min())) - 2 * radius


@pytest.mark.slow
@pytest.mark.parametrize("n", [2, 9, PAIRWISE_MAX, PAIRWISE_MAX + 1, 2000])
@pytest.mark.parametrize("spread", [0.25, 1.0, 30.0])   # crowded, grid-like, sparse
def test_min_gap_equals_brute_force(n, spread):
    rng = np.random.default_rng(n)
    p = rng.uniform(-3.0, spread * np.sqrt(n), size=(n, 2))
    assert min_gap(p, 0.1) == brute(p, 0.1)


@pytest.mark.slow
def test_closest_pair_across_a_cell_corner_and_far_from_the_rest():
    # cells are 4 r = 0.4 m from the lowest robot; the closest pair straddles a corner
    rng = np.random.default_rng(1)
    p = rng.uniform(0.0, 40.0, size=(PAIRWISE_MAX + 100, 2))
    p[0] = (0.0, 0.0)
    p[1:3] = [(0.399, 0.399), (0.401, 0.401)]      # 2.83 mm apart, cells (0,0) and (1,1)
    assert min_gap(p, 0.1) == pytest.approx(np.hypot(0.002, 0.002) - 0.2, abs=1e-12)
    assert min_gap(p, 0.1) == brute(p, 0.1)


def test_a_sparse_swarm_with_no_pair_within_a_cell():
    # a line of robots 1 m apart: no two share a 0.4 m neighbourhood, the k-d tree answers
    p = np.stack([np.arange(PAIRWISE_MAX + 10, dtype=float), np.zeros(PAIRWISE_MAX + 10)],
                 axis=1)
    assert min_gap(p, 0.1) == pytest.approx(0.8)
    assert min_gap(p[:1], 0.1) == float("inf")


def test_metrics_mean_speed_over_active_robots_only():
    m = Metrics(0.1)
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]])
    vel = np.array([[3.0, 4.0], [0.0, 1.0], [100.0, 0.0]])
    m.update(pos, np.ones(3, bool), vel, np.array([True, True, False]))
    m.update(pos, np.array([True, True, False]), vel, np.array([True, False, False]))
    assert m.mean_speed == pytest.approx((5 + 1 + 5) / 3)
    assert m.min_separation == pytest.approx(0.8)


@pytest.mark.parametrize("n", [40, PAIRWISE_MAX + 60])
def test_rows_left_out_are_not_compared(n):
    # removed robots are NaN rows; a left-out pair closer than any other must not count
    rng = np.random.default_rng(3)
    p = rng.uniform(0.0, 0.5 * np.sqrt(n), size=(n, 2))
    present = rng.random(n) < 0.7
    p[~present] = np.nan
    p[np.flatnonzero(~present)[:2]] = [(1.0, 1.0), (1.0, 1.0001)]
    assert min_gap(p, 0.1, present) == brute(p[present], 0.1)
