"""The benchmark's bare engine does the same work as the simulation it is compared with
(no timing is asserted: speed targets are measured by ``swarmphys bench``)."""

from swarmphys import bench


def test_bare_engine_stays_in_step_with_the_simulation():
    for lidar in ("segment", "fast"):
        r = bench.side_by_side("corridor", 60, lidar)
        assert r["in_sync"] and r["steps"] == 60 and r["robots"] == 12
        assert r["ms_per_step"] > 0 and r["bare_ms_per_step"] > 0


def test_sweep_grid_is_the_papers():
    assert len(bench.SWEEP_VALUES) == 100
    assert bench.SWEEP_VALUES[0] == 0.1 and bench.SWEEP_VALUES[-1] == 10.0
    assert bench.SWEEP_VALUES[24] == 2.5
