"""The benchmark's bare engine does the same work as the simulation it is compared with
(no timing is asserted: speed targets are measured by ``swarmphys bench``)."""

import pytest

from swarmphys.tools import bench


@pytest.mark.slow
def test_bare_engine_stays_in_step_with_the_simulation():
    for lidar in ("segment", "fast"):
        r = bench.side_by_side("corridor", 60, lidar)
        assert r["in_sync"] and r["steps"] == 60 and r["robots"] == 12
        assert r["ms_per_step"] > 0 and r["bare_ms_per_step"] > 0


def test_sweep_grid_is_the_papers():
    assert len(bench.SWEEP_VALUES) == 100
    assert bench.SWEEP_VALUES[0] == 0.1 and bench.SWEEP_VALUES[-1] == 10.0
    assert bench.SWEEP_VALUES[24] == 2.5


@pytest.mark.slow
def test_the_bare_engine_applies_each_fault_with_its_meaning():
    """vanish removes the robot, motor_weak lowers its force limit, fail and leader_loss
    make a static obstacle, crashes and arrivals follow: the twin stays in sync."""
    from pathlib import Path

    import numpy as np

    from swarmphys import Simulation, load_scenario

    noisy = Path(__file__).resolve().parents[1] / "golden" / "noisy.yaml"
    sim = Simulation(load_scenario(noisy))
    bare = bench.BareEngine(sim)
    steps, _, _ = bench.interleave(sim, bare, 400)
    kinds = {f["kind"] for f in sim.faults_applied}
    assert {"vanish", "motor_weak", "leader_loss"} <= kinds and sim.crashes and steps > 100
    np.testing.assert_array_equal(bare.world.positions(), sim.world.positions())
    assert list(bare.world.in_world) == list(sim.world.in_world)
    weak = next(f for f in sim.faults_applied if f["kind"] == "motor_weak")["robot"]
    if sim.world.joints[weak] is not None:
        assert bare.world.joints[weak].max_force == sim.world.joints[weak].max_force == \
            0.3 * sim.scenario.robots.max_force


def test_the_small_step_section_times_both_steps():
    r = bench.small_step(quick=True)
    assert r["runs"] == 5 and r["steps"] == 140
    for key in ("small", "general"):
        total = r[key]["ms_per_step"]
        assert total > 0 and 0 < sum(r[key]["phases_ms"].values()) <= total * 1.01
    lines = bench.format_small(r)
    assert lines[1].startswith("9. small-swarm step: square9")
    assert [x.split()[0] for x in lines[3:5]] == ["general", "small"]


def test_the_small_step_section_refuses_a_run_that_does_not_take_it():
    from swarmphys.errors import UsageError

    with pytest.raises(UsageError, match=r"step 'small' does not model this run: 100 robots"):
        bench.phase_run(bench.scenario("crowd100"), 2, True)


@pytest.mark.slow
def test_the_rigid_floor_twin_follows_the_small_step_to_the_end():
    """Section 9's rigid paper run: its bare twin ends where the small step's whole run
    ends (the same commands, substeps, crashes and arrivals), with every part timed."""
    from swarmphys import Simulation, load_scenario

    (r,) = bench.small_floor(quick=True, names=("paper/square9",))
    whole = Simulation(load_scenario("paper/square9")).run()
    assert r["in_sync"] and r["steps"] == whole.steps > 100
    assert r["mean_substeps"] >= whole.scenario.physics.substeps
    assert all(v > 0 for v in r["us_per_step"].values()) and r["ratio"] > r["ratio_with_io"]
    lines = bench.format_floor([r], bench.TARGETS)
    assert lines[2].split()[0] == "paper/square9" and "phases" in lines[3]


@pytest.mark.slow
def test_the_map_benchmark_compares_the_same_walls():
    """Section 10's plan: the PNG's boxes and the hand-drawn boxes are the same walls
    (every ray of the 1,000 robots hits or misses alike, readings within rounding)."""
    r = bench.map_walls(quick=True)
    assert r["pixels"] == 1_000_000 and r["robots"] == 1000 and r["drawn_boxes"] == 360
    assert 0 < r["map_boxes"] < r["drawn_boxes"]
    assert r["same_hits"] and r["largest_difference_m"] < 1e-12
    assert r["map_scan_ms"] > 0 and r["boxes_scan_ms"] > 0



def test_the_startup_section_times_help_against_a_bare_interpreter(monkeypatch):
    """Section 12 with fake children: the cost is the median above ``python -c pass``,
    the untimed first run of each command left out."""
    from swarmphys.tools import startup

    times = {"pass": [9.0, 0.05, 0.06, 0.04], "--help": [9.0, 0.10, 0.30, 0.09],
             "scenarios": [9.0, 0.20, 0.12, 0.13]}

    def child(argv):
        return (t := times[argv[-1]].pop(0)), 2 * t

    monkeypatch.setattr(startup, "_child", child)
    monkeypatch.setattr(startup, "loaded_by_cli", lambda: [])
    monkeypatch.setattr(startup, "COMMANDS", {"python": ["-c", "pass"],
                                              "--help": ["--help"], "scenarios": ["scenarios"]})
    res = startup.startup(runs=3)
    m = res["median"]
    assert m["python"]["cpu_s"] == 0.05 and m["--help"]["wall_s"] == 0.20
    assert abs(m["--help"]["cpu_above_python_s"] - 0.05) < 1e-12
    assert abs(m["scenarios"]["cpu_above_python_s"] - 0.08) < 1e-12
    text = "\n".join(startup.format_startup(res))
    assert "+0.050  ok" in text and "loads none of numba" in text
