"""Communication: who hears whose position, and the leader estimate it gives (eq. 3)."""

import numpy as np
import pytest

from swarmphys import Simulation, scenario_from_data
from swarmphys.core.swarm.leader import LeaderEstimator
from swarmphys.output.report import build_report, deterministic_part


def estimator(leader=None, **comm):
    data = {"robots": {"count": 5, "formation": {"type": "line", "start": [1, 1],
                                                  "end": [3, 1]}},
            "communication": comm}
    if leader is not None:
        data["leader"] = leader
    sc = scenario_from_data(data)
    return LeaderEstimator(sc, np.random.default_rng(0))


def test_everyone_hears_everyone_is_the_global_leader_bit_for_bit():
    rng = np.random.default_rng(11)
    est = estimator(range=None, loss=0.0)
    for _ in range(50):
        pos = rng.uniform(0, 10, (5, 2)) * rng.choice([1e-3, 1.0, 1e3])
        active = rng.random(5) < 0.7
        if not active.any():
            continue
        leader, has = est.estimate_all(pos, active)[:2]
        want = pos[active].mean(axis=0)
        assert has.all()
        assert np.array_equal(leader, np.broadcast_to(want, (5, 2)))


def test_a_huge_range_agrees_with_the_global_leader():
    pos = np.random.default_rng(2).uniform(0, 5, (5, 2))
    active = np.array([True, True, False, True, True])
    leader, has = estimator(range=1e6, loss=0.0).estimate_all(pos, active)[:2]
    assert np.array_equal(has, active)
    np.testing.assert_allclose(leader[active], np.broadcast_to(pos[active].mean(0), (4, 2)),
                               rtol=0, atol=1e-12)


def test_small_range_estimates_match_a_hand_computation():
    # x = 0, 1, 2, 3.5, 4.4 on a line; range 1.2 (centre to centre)
    pos = np.array([[0, 0], [1, 0], [2, 0], [3.5, 0], [4.4, 0]], float)
    active = np.ones(5, bool)
    leader, has = estimator(range=1.2).estimate_all(pos, active)[:2]
    # 0 hears 1; 1 hears 0, 2; 2 hears 1; 3 hears 4; 4 hears 3
    want = [[0.5, 0], [1.0, 0], [1.5, 0], [3.95, 0], [3.95, 0]]
    np.testing.assert_allclose(leader, want, rtol=0, atol=1e-15)
    assert has.all()
    # robot 2 inactive: 1 hears only 0, 2 has no estimate
    active[2] = False
    leader, has = estimator(range=1.2).estimate_all(pos, active)[:2]
    np.testing.assert_allclose(leader[[0, 1, 3, 4]], [[0.5, 0], [0.5, 0], [3.95, 0],
                                                      [3.95, 0]], atol=1e-15)
    assert not has[2]


def test_a_physical_leader_is_known_only_to_those_who_hear_it():
    pos = np.array([[0, 0], [1, 0], [2, 0], [3.5, 0], [4.4, 0]], float)
    est = estimator({"type": "robot", "id": 1}, range=1.2)
    leader, has = est.estimate_all(pos, np.ones(5, bool))[:2]
    assert has.tolist() == [True, True, True, False, False]
    assert np.array_equal(leader[has], np.tile(pos[1], (3, 1)))


def test_total_loss_leaves_each_robot_alone():
    pos = np.array([[0, 0], [1, 0], [2, 0], [3.5, 0], [4.4, 0]], float)
    leader, has = estimator(range=None, loss=1.0).estimate_all(pos, np.ones(5, bool))[:2]
    assert np.array_equal(leader, pos) and has.all()
    est = estimator({"type": "robot", "id": 3}, loss=1.0)
    leader, has = est.estimate_all(pos, np.ones(5, bool))[:2]
    assert has.tolist() == [False, False, False, True, False]


def test_loss_drops_messages_at_the_stated_rate():
    est = estimator(range=None, loss=0.3)
    pos = np.random.default_rng(0).uniform(0, 1, (200, 2))
    rx, _ = est.heard(pos)
    kept = len(rx) / (200 * 199)
    assert kept == pytest.approx(0.7, abs=0.01)  # 39 800 draws: σ ≈ 0.0023


SQUARE = {
    "name": "comm", "seed": 5, "max_steps": 150,
    "robots": {"count": 9, "formation": {"type": "grid", "center": [1.5, 3.0],
                                         "spacing": 0.4}},
    "obstacles": [{"type": "circle", "center": [4.0, 3.0], "radius": 0.5}],
}


def report(**comm):
    sc = scenario_from_data({**SQUARE, "communication": comm})
    return deterministic_part(build_report(Simulation(sc).run()))


def test_the_report_gives_the_spread_of_estimates():
    full = report()
    assert full["leader_spread"] == {"mean": 0.0, "max": 0.0, "without_leader": 0.0}
    near = report(range=0.45, loss=0.2)
    assert 0 < near["leader_spread"]["mean"] <= near["leader_spread"]["max"]
    # a robot hearing only its grid neighbours (0.4 m) is off the centre by at most 0.8 m
    # at the start; the swarm spreads out later, so allow more but not the arena
    assert near["leader_spread"]["max"] < 4.0
    assert near == report(range=0.45, loss=0.2)  # seeded


def test_communication_does_not_move_the_other_generators():
    sc = scenario_from_data({**SQUARE, "communication": {"range": 0.45, "loss": 0.5}})
    plain = scenario_from_data(SQUARE)
    a, b = Simulation(sc), Simulation(plain)
    assert np.array_equal(a.world.positions(), b.world.positions())
    assert a.sensor_rng.random() == b.sensor_rng.random()
    assert a.fault_rng.random() == b.fault_rng.random()


def test_global_virtual_leader_is_numpys_mean_bit_for_bit():
    # eq. (3) is computed by a compiled loop; it must sum as numpy does
    estimator = LeaderEstimator(scenario_from_data(SQUARE))
    rng = np.random.default_rng(7)
    for _ in range(300):
        n = int(rng.integers(1, 700))
        p = rng.normal(size=(n, 2)) * rng.uniform(0.1, 100.0)
        active = rng.random(n) < rng.uniform(0.05, 1.0)
        leader = estimator.global_leader(p, active)
        if active.any():
            want = p[active].mean(axis=0)
            assert (leader[0], leader[1]) == (want[0], want[1])
        else:
            assert leader is None
