"""Each fault kind changes what it should and nothing else."""

import csv

import numpy as np
import pytest

from swarmphys import Simulation, Status, scenario_from_data
from swarmphys.output.events import EventStream
from swarmphys.output.report import build_report, deterministic_part

BASE = {
    "name": "faults",
    "seed": 3,
    "max_steps": 60,
    "arena": {"size": [4.0, 3.0]},
    "robots": {"count": 4, "formation": {"type": "grid", "center": [1.0, 1.5], "spacing": 0.4}},
    "target": {"center": [3.5, 1.5], "radius": 0.3},
    "obstacles": [{"type": "box", "center": [1.0, 2.05], "size": [1.0, 0.3]}],
}


def scenario(faults=(), **extra):
    return scenario_from_data({**BASE, **extra, "faults": list(faults)})


def run(sc, steps=None, **kw):
    sim = Simulation(sc, **kw)
    trace = [sim.world.positions()]
    readings = []
    for _ in range(steps or sc.max_steps):
        if not sim.step():
            break
        trace.append(sim.world.positions())
        readings.append(sim.readings.copy())
    return sim, np.array(trace), readings


def test_fail_freezes_the_robot_and_is_reported(tmp_path):
    sc = scenario([{"kind": "fail", "robot": 2, "step": 10}])
    path = tmp_path / "ev.csv"
    with EventStream(str(path)) as stream:
        sim, trace, _ = run(sc, event_sink=stream.write)
    assert sim.status[2] == Status.FAILED
    frozen = trace[10:, 2]
    assert np.array_equal(frozen, np.broadcast_to(trace[10, 2], frozen.shape))
    assert not np.array_equal(trace[0, 2], trace[10, 2])  # it was moving before
    assert sim.world.in_world[2]  # still an obstacle
    report = build_report(sim)
    assert [(f["step"], f["robot"], f["kind"]) for f in report["faults"]] == [(10, 2, "fail")]
    assert report["robots"]["failed"] == 1
    rows = [r for r in csv.DictReader(path.open()) if r["category"] == "fault"]
    assert [(r["step"], r["robot"], r["other"]) for r in rows] == [("10", "2", "fail")]
    assert float(rows[0]["x"]) == pytest.approx(trace[10, 2, 0])


def test_vanish_takes_the_robot_out_of_the_world():
    sim, trace, _ = run(scenario([{"kind": "vanish", "robot": 1, "step": 5}]))
    assert sim.status[1] == Status.FAILED
    assert not sim.world.in_world[1]
    assert np.all(np.isfinite(trace[5, 1]))  # step 5 fires after 5 steps
    assert np.all(np.isnan(trace[6:, 1]))
    assert sim.world.shapes[1] not in sim.world.space.shapes
    assert build_report(sim)["faults"][0]["kind"] == "vanish"


def _first_readings(faults, step):
    """Readings at the step the fault takes effect, for a faulted and a clean run."""
    _, _, clean = run(scenario(), steps=step + 1)
    _, _, hit = run(scenario(faults), steps=step + 1)
    return clean[step], hit[step]


def test_lidar_off_reads_none_and_touches_nobody_else():
    clean, hit = _first_readings([{"kind": "lidar_off", "robot": 0, "step": 4}], 4)
    assert np.isfinite(clean[0]).any()  # robot 0 sees the box above it
    assert np.all(np.isinf(hit[0]))
    assert np.array_equal(clean[1:], hit[1:])
    sim, _, readings = run(scenario([{"kind": "lidar_off", "robot": 0, "step": 4}]), steps=40)
    assert all(np.all(np.isinf(r[0])) for r in readings[4:])
    assert sim.status[0] == Status.ACTIVE


def test_lidar_degrade_adds_noise_and_dropout_to_that_robot_only():
    clean, hit = _first_readings(
        [{"kind": "lidar_degrade", "robot": 0, "step": 4, "noise": 0.01}], 4)
    seen = np.isfinite(clean[0])
    assert seen.any()
    assert np.array_equal(np.isfinite(hit[0]), seen)
    assert not np.array_equal(clean[0][seen], hit[0][seen])
    assert np.all(np.abs(clean[0][seen] - hit[0][seen]) < 0.06)  # 6 σ
    assert np.array_equal(clean[1:], hit[1:])
    _, full_drop = _first_readings(
        [{"kind": "lidar_degrade", "robot": 0, "step": 4, "noise": 0.0, "dropout": 1.0}], 4)
    assert np.all(np.isinf(full_drop[0]))


def test_motor_weak_lowers_the_force_limit_and_the_acceleration():
    solo = {"robots": {"count": 1, "formation": {"type": "explicit", "positions": [[1, 1.5]]}},
            "obstacles": [], "behaviors": {"move_to_goal": {"weight": 1.0, "speed": 1.0}}}
    weak = Simulation(scenario([{"kind": "motor_weak", "robot": 0, "step": 0, "factor": 0.1}],
                               **solo))
    strong = Simulation(scenario(**solo))
    weak.step()
    strong.step()
    assert weak.world.joints[0].max_force == pytest.approx(1.0)  # 0.1 × 10 N
    assert strong.world.joints[0].max_force == 10.0
    # 1 N on 1 kg for 0.1 s gives at most 0.1 m/s; 10 N reaches the 1 m/s command
    assert np.hypot(*weak.world.velocities()[0]) <= 0.1 + 1e-9
    assert np.hypot(*strong.world.velocities()[0]) > 0.8
    assert weak.status[0] == Status.ACTIVE
    assert build_report(weak)["faults"][0]["factor"] == 0.1


def test_leader_loss_fails_the_physical_leader_or_the_robot_nearest_the_virtual_one():
    nine = {"robots": {"count": 9, "formation": {"type": "grid", "center": [1.0, 1.2],
                                                  "spacing": 0.4}}, "obstacles": []}
    sim, _, _ = run(scenario([{"kind": "leader_loss", "step": 3}],
                             leader={"type": "robot", "id": 7}, **nine), steps=5)
    assert sim.status[7] == Status.FAILED and sim.faults_applied[0]["robot"] == 7
    assert not np.any(sim.leader.estimate_all(sim.world.positions(), sim.active)[1])
    sim, _, _ = run(scenario([{"kind": "leader_loss", "step": 0}], **nine), steps=1)
    assert sim.faults_applied[0]["robot"] == 4  # the centre of the 3 × 3 grid
    assert np.sum(sim.status == Status.FAILED) == 1


def test_probability_faults_are_seeded_and_fire_once():
    faults = [{"kind": "fail", "robot": 3, "probability": 0.1}]
    a, _, _ = run(scenario(faults))
    b, _, _ = run(scenario(faults))
    assert len(a.faults_applied) == 1
    assert a.faults_applied == b.faults_applied
    assert a.faults_applied[0]["trigger"] == "probability"
    never, _, _ = run(scenario([{"kind": "fail", "robot": 3, "probability": 0.0}]))
    assert never.faults_applied == []
    now, _, _ = run(scenario([{"kind": "fail", "robot": 3, "probability": 1.0}]), steps=1)
    assert now.faults_applied[0]["step"] == 0


def test_a_fault_on_an_inactive_robot_does_not_fire():
    sim, _, _ = run(scenario([{"kind": "fail", "robot": 1, "step": 2},
                              {"kind": "lidar_off", "robot": 1, "step": 4}]))
    assert [f["kind"] for f in sim.faults_applied] == ["fail"]


def test_a_fault_that_never_comes_due_changes_nothing():
    clean = deterministic_part(build_report(run(scenario())[0]))
    late = deterministic_part(build_report(
        run(scenario([{"kind": "fail", "robot": 1, "step": 10**6},
                      {"kind": "fail", "robot": 2, "probability": 0.0}]))[0]))
    for rep in (clean, late):   # the hash names the faults; the path: faults take the general step
        rep.pop("scenario_hash")
        rep.pop("step_path")
    assert clean == late


@pytest.mark.parametrize("fault, key", [
    ({"kind": "fail", "robot": 0}, "faults.0"),
    ({"kind": "fail", "robot": 0, "step": 1, "probability": 0.5}, "faults.0"),
    ({"kind": "motor_weak", "robot": 0, "step": 1, "factor": 0}, "faults.0.factor"),
    ({"kind": "fail", "robot": 0, "step": 1, "factor": 0.5}, "faults.0.factor"),
    ({"kind": "melt", "robot": 0, "step": 1}, "faults.0"),
])
def test_bad_faults_are_scenario_errors(fault, key):
    from swarmphys.errors import ScenarioError

    with pytest.raises(ScenarioError) as e:
        scenario([fault])
    assert e.value.key == key
