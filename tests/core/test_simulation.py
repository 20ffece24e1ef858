"""A run's life cycle (SPEC §1.1, §1.7, §1.8): leaders, arrivals, faults, end reasons.

``Simulation.reset(seed)`` gives the same bits as a fresh ``Simulation``; the end
rules keep terminated apart from truncated; observers hear the phases in order."""

from pathlib import Path

import numpy as np
import pytest
from scenario_helpers import explicit, simulation

from swarmphys import Simulation, Status, load_scenario
from swarmphys.core.simulation import PHASES
from swarmphys.core.swarm.leader import LeaderEstimator
from swarmphys.core.swarm.status import TERMINATED, TRUNCATED
from swarmphys.output.report import build_report, deterministic_part
from swarmphys.spec.scenario import Scenario

GOAL = {"move_to_goal": {"weight": 1.0, "speed": 1.0}}


def trajectory(sim) -> np.ndarray:
    return sim.trajectory.arrays()["positions"]


def first_inside(traj: np.ndarray, center, radius) -> int:
    """First step whose end position is within the target (hand rule of SPEC §1.7)."""
    d = np.hypot(traj[:, 0] - center[0], traj[:, 1] - center[1])
    return int(np.flatnonzero(d <= radius)[0])


# --- arrival policies ------------------------------------------------------------


def test_remove_takes_the_robot_out_of_the_world():
    sim = simulation(robots=explicit((1.0, 1.0)), behaviors=GOAL,
                     target={"center": [1.5, 1.0], "radius": 0.1, "on_arrival": "remove"},
                     record_trajectory=True)
    body = sim.world.bodies[0]
    sim.run()
    traj = trajectory(sim)
    assert sim.end_reason == "all_done"
    assert sim.status[0] == Status.ARRIVED
    assert not sim.world.in_world[0] and body not in sim.world.space.bodies
    assert np.isnan(sim.positions[0]).all() and np.isnan(traj[-1, 0]).all()
    step = int(sim.arrival_step[0])
    # 1 m/s after ~0.1 s of acceleration: centre within 0.1 of x = 1.5 after 0.4 m, step 5
    assert step == 5 == sim.steps
    assert np.isfinite(traj[step - 1, 0]).all()
    assert np.hypot(*(traj[step - 1, 0] - (1.5, 1.0))) > 0.1
    r = build_report(sim)
    assert r["robots"]["arrived"] == 1 and r["arrival_steps"] == [5]
    assert r["first_arrival_step"] == r["last_arrival_step"] == 5


def test_stop_parks_the_robot_as_an_obstacle():
    # robot 0 reaches the target and parks; robot 1, following behind it, runs into it
    sim = simulation(robots=explicit((1.0, 1.0), (0.5, 1.0)), behaviors=GOAL,
                     target={"center": [1.6, 1.0], "radius": 0.15, "on_arrival": "stop"},
                     stall={"steps": 10, "distance": 0.01}, max_steps=60,
                     record_trajectory=True)
    sim.run()
    traj = trajectory(sim)
    k = int(sim.arrival_step[0])
    assert k > 0 and sim.status[0] == Status.ARRIVED
    assert np.hypot(*(traj[k, 0] - (1.6, 1.0))) <= 0.15
    assert (traj[k:, 0] == traj[k, 0]).all()          # never moves again, even when hit
    assert sim.world.in_world[0]
    # robot 1 is blocked by it: pressed against it, never arriving
    assert sim.arrival_step[1] == -1 and sim.status[1] == Status.ACTIVE
    gap = np.hypot(*(traj[-1, 1] - traj[-1, 0])) - 0.2
    assert gap == pytest.approx(0.0, abs=0.02 * 0.1)
    assert sim.collisions.counts()["robot_robot"]["episodes"] == 1
    assert sim.end_reason == "stall"


def test_stopped_robot_is_seen_by_lidar():
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.5)), behaviors={},
                     target={"center": [1.0, 1.0], "radius": 0.1, "on_arrival": "stop"})
    sim.step()                                          # robot 0 arrives at once
    assert sim.status[0] == Status.ARRIVED
    sim.step()
    assert sim.readings[1, 9] == pytest.approx(0.5 - 0.2, abs=1e-9)   # ray 9 along −y


def test_continue_counts_and_keeps_moving():
    # both robots move along +x at 1 m/s until their leader (the midpoint) is at the
    # target: robot 0 arrives first, stays active and drives on; robot 1 arrives later
    sim = simulation(robots=explicit((1.0, 1.0), (0.4, 1.0)), behaviors=GOAL,
                     target={"center": [2.0, 1.0], "radius": 0.35, "on_arrival": "continue"},
                     record_trajectory=True, max_steps=60)
    sim.run()
    traj = trajectory(sim)
    k0, k1 = (int(a) for a in sim.arrival_step)
    assert k0 == first_inside(traj[:, 0], (2.0, 1.0), 0.35)
    assert k1 == first_inside(traj[:, 1], (2.0, 1.0), 0.35)
    assert 0 < k0 < k1 == sim.steps
    assert (sim.status == Status.ACTIVE).all()
    assert traj[k1, 0, 0] > traj[k0, 0, 0] + 0.3            # kept moving after arriving
    assert sim.end_reason == "all_arrived"
    assert build_report(sim)["robots"]["arrived"] == 2


# --- leaders -------------------------------------------------------------------------


def test_virtual_leader_is_mean_of_active_robots():
    pos = [(1.0, 1.0), (2.0, 1.0), (1.5, 1.6)]
    sim = simulation(robots=explicit(*pos), behaviors={},
                     faults=[{"step": 1, "robot": 2, "kind": "fail"}])
    np.testing.assert_allclose(sim.leader_position, [1.5, 1.2], atol=1e-12)
    sim.step()
    np.testing.assert_allclose(sim.leader_position, [1.5, 1.2], atol=1e-12)
    sim.step()                                            # robot 2 failed before this step
    np.testing.assert_allclose(sim.leader_position, [1.5, 1.0], atol=1e-12)


def test_leader_estimator_by_hand():
    sc = Scenario()
    est = LeaderEstimator(sc)
    pos = np.array([[0.0, 0.0], [2.0, 0.0], [9.0, 9.0], [1.0, 3.0]])
    active = np.array([True, True, False, True])
    lead, has = est.estimate_all(pos, active)[:2]
    np.testing.assert_allclose(lead, [[1.0, 1.0]] * 4)
    assert has.all()
    lead, has = est.estimate_all(pos, np.zeros(4, bool))[:2]
    assert not has.any() and est.global_leader(pos, np.zeros(4, bool)) is None


def test_physical_leader_lost_stops_move_to_goal():
    # robot 0 leads; move_to_goal points from it to the target until it fails at step 3
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.5)), leader={"type": "robot", "id": 0},
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 0.5}},
                     target={"center": [3.0, 1.0], "radius": 0.2},
                     faults=[{"step": 3, "robot": 0, "kind": "fail"}], max_steps=10)
    for _ in range(3):
        lead = sim.world.positions()[0]
        sim.step()
        np.testing.assert_allclose(sim.leader_position, lead, atol=1e-12)
        d = np.array([3.0, 1.0]) - lead
        np.testing.assert_allclose(sim.command[1], 0.5 * d / np.hypot(*d), rtol=1e-9)
    sim.step()
    assert sim.status[0] == Status.FAILED
    assert sim.leader_position is None
    np.testing.assert_array_equal(sim.command, np.zeros((2, 2)))


def test_physical_leader_is_not_the_mean():
    sim = simulation(robots=explicit((1.0, 1.0), (2.0, 1.6)), leader={"type": "robot", "id": 1},
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
                     target={"center": [2.0, 0.6], "radius": 0.1})
    sim.step()
    np.testing.assert_allclose(sim.command, [[0.0, -1.0], [0.0, -1.0]], atol=1e-12)


# --- faults ------------------------------------------------------------------------


def test_failed_robot_stays_put_as_an_obstacle():
    # robot 1 fails before step 1; robot 0 is driven into it and pushes on it
    sim = simulation(robots=explicit((1.0, 1.0), (1.5, 1.0)),
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 1.0}},
                     leader={"type": "robot", "id": 0},
                     target={"center": [3.5, 1.0]},
                     faults=[{"step": 0, "robot": 1, "kind": "fail"}], max_steps=20,
                     record_trajectory=True)
    sim.step()
    assert sim.readings[0, 0] == pytest.approx(0.5 - 0.2, abs=1e-9)
    sim.run()
    traj = trajectory(sim)
    assert (traj[:, 1] == [1.5, 1.0]).all()
    assert [(f["step"], f["robot"], f["kind"]) for f in sim.faults_applied] == [(0, 1, "fail")]
    assert build_report(sim)["robots"]["failed"] == 1
    assert traj[-1, 0, 0] == pytest.approx(1.3, abs=0.02 * 0.1)     # pressed against it
    assert sim.collisions.counts()["robot_robot"]["episodes"] == 1


def test_fault_on_an_inactive_robot_is_ignored():
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.5)), behaviors={},
                     target={"center": [1.0, 1.0], "radius": 0.1},
                     faults=[{"step": 2, "robot": 0, "kind": "fail"}], max_steps=5)
    sim.run()
    assert sim.status[0] == Status.ARRIVED and sim.faults_applied == []


# --- end reasons ---------------------------------------------------------------------


def test_end_max_steps():
    sim = simulation(behaviors=GOAL, max_steps=7)
    sim.run()
    assert (sim.end_reason, sim.steps) == ("max_steps", 7)
    assert not sim.step() and sim.steps == 7


def test_end_stall_when_nobody_moves():
    # no behavior at all: nobody moves; the window of 6 steps is full after step 6
    sim = simulation(robots=explicit((1.0, 1.0), (2.0, 1.0)), behaviors={},
                     stall={"steps": 6, "distance": 0.0}, max_steps=100)
    sim.run()
    assert (sim.end_reason, sim.steps) == ("stall", 6)


def test_slow_robot_is_not_a_stall():
    # 0.05 m/s is 0.05 m over 10 steps, more than the 0.04 m stall distance
    sim = simulation(robots=explicit((1.0, 1.0), max_speed=0.05),
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 0.05}},
                     stall={"steps": 10, "distance": 0.04}, max_steps=30)
    sim.run()
    assert sim.end_reason == "max_steps"
    sim = simulation(robots=explicit((1.0, 1.0), max_speed=0.05),
                     behaviors={"move_to_goal": {"weight": 1.0, "speed": 0.05}},
                     stall={"steps": 10, "distance": 0.06}, max_steps=30)
    sim.run()
    assert (sim.end_reason, sim.steps) == ("stall", 10)


def test_end_all_done_when_every_robot_failed():
    sim = simulation(robots=explicit((1.0, 1.0)), behaviors=GOAL,
                     faults=[{"step": 0, "robot": 0, "kind": "fail"}])
    assert not sim.step()
    assert (sim.end_reason, sim.steps) == ("all_done", 0)


def test_end_all_done_when_everyone_arrived():
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.3)), behaviors=GOAL,
                     target={"center": [1.6, 1.15], "radius": 0.3})
    sim.run()
    assert sim.end_reason == "all_done"
    assert (sim.status == Status.ARRIVED).all()
    assert sim.steps == int(sim.arrival_step.max())


ROOT = Path(__file__).resolve().parents[2]
CASES = {
    "square9": (ROOT / "scenarios" / "square9.yaml", ["max_steps=400"]),
    "noisy": (ROOT / "tests" / "golden" / "noisy.yaml", []),   # faults, lossy radio, noise
    "physical": (ROOT / "scenarios" / "leader_failure" / "physical.yaml", ["max_steps=300"]),
}


class Rows:
    """An event sink that keeps the rows of every step."""

    def __init__(self) -> None:
        self.rows: list[dict] = []

    def __call__(self, rows: list[dict]) -> None:
        self.rows.extend(rows)


def outcome(sim: Simulation, events: Rows) -> dict:
    """Everything a run produces that must repeat bit for bit."""
    report = deterministic_part(build_report(sim))
    report.pop("scenario_hash")
    arrays = {k: v.tobytes() for k, v in sim.trajectory.arrays().items()}
    return {"report": report, "trajectory": arrays, "events": events.rows}


def fresh(case: str, seed: int | None = None) -> dict:
    path, overrides = CASES[case]
    events = Rows()
    sim = Simulation(load_scenario(path, overrides, seed), record_trajectory=True,
                     event_sink=events)
    return outcome(sim.run(), events)


@pytest.mark.parametrize("case", sorted(CASES))
def test_reset_after_a_partial_run_repeats_a_fresh_run(case):
    path, overrides = CASES[case]
    events = Rows()
    sim = Simulation(load_scenario(path, overrides), record_trajectory=True, event_sink=events)
    for _ in range(120):
        sim.step()
    assert sim.steps > 50 and (sim.collisions.events or sim.faults_applied or case == "square9")
    events.rows.clear()  # the sink itself is the caller's: only the simulation starts over
    sim.reset()
    assert sim.steps == 0 and sim.end_reason is None and len(sim.trajectory.positions) == 1
    assert outcome(sim.run(), events) == fresh(case)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["noisy", "physical"])
def test_reset_with_a_new_seed_is_a_fresh_run_with_that_seed(case):
    path, overrides = CASES[case]
    events = Rows()
    sim = Simulation(load_scenario(path, overrides), record_trajectory=True, event_sink=events)
    sim.run()
    first = outcome(sim, events)
    events.rows.clear()
    sim.reset(seed=12)
    assert sim.scenario.seed == 12
    again = outcome(sim.run(), events)
    assert again == fresh(case, seed=12)
    assert again["trajectory"]["positions"] != first["trajectory"]["positions"]


def test_end_reasons_are_either_terminated_or_truncated():
    sq = ROOT / "scenarios" / "square9.yaml"
    stalled = Simulation(load_scenario(sq)).run()          # pinned: ends on a stall
    assert stalled.end_reason == "stall" and stalled.truncated and not stalled.terminated
    capped = Simulation(load_scenario(sq, ["max_steps=30"])).run()
    assert capped.end_reason == "max_steps" and capped.truncated and capped.steps == 30
    done = Simulation(load_scenario(sq, ["target.radius=2.5", "target.center=[2.0, 3.0]"])).run()
    assert done.end_reason == "all_done" and done.terminated and not done.truncated
    assert TERMINATED.isdisjoint(TRUNCATED)


class Log:
    phases = ("reset", "begin", *PHASES)

    def __init__(self) -> None:
        self.heard: list[tuple[int, str]] = []

    def on_phase(self, sim, phase: str) -> None:
        self.heard.append((sim.steps, phase))


def test_observers_hear_every_phase_in_order_and_reset():
    sim = Simulation(load_scenario(ROOT / "scenarios" / "square9.yaml", ["max_steps=2"]))
    log = Log()
    sim.attach(log)
    sim.run()
    one = ["begin", *PHASES]
    assert [p for _, p in log.heard] == ["reset", *one, *one]
    assert [s for s, p in log.heard if p == "physics"] == [1, 2]   # steps counts in physics
    sim.reset()
    assert log.heard[-1] == (0, "reset")


def test_a_swarm_the_faults_empty_ends_before_its_physics():
    sim = Simulation(load_scenario(ROOT / "scenarios" / "square9.yaml", [
        "robots.count=1", "robots.formation={type: explicit, positions: [[1.5, 3.0]]}",
        "faults=[{kind: vanish, robot: 0, step: 3}]"]), record_trajectory=True)
    log = Log()
    sim.attach(log)
    sim.run()
    assert sim.end_reason == "all_done" and sim.steps == 3
    assert [p for _, p in log.heard[-3:]] == ["begin", "faults", "end"]
    assert len(sim.trajectory.positions) == 4
    assert np.isnan(sim.world.positions()).all()


@pytest.mark.parametrize("lidar", ["fast", "segment"])  # the small-swarm step, the general
def test_sensed_robots_are_the_rows_of_sensed_the_active_robots_at_the_steps_start(lidar):
    from scenario_helpers import scenario

    sc = scenario(robots=explicit((1.0, 1.0), (3.0, 1.0), (1.0, 1.5)), behaviors={},
                  target={"center": [3.0, 1.0], "radius": 0.2, "on_arrival": "remove"})
    sim = Simulation(sc, lidar=lidar)
    assert (sim.small is not None) == (lidar == "fast")
    assert sim.sensed_robots is None                   # no step begun
    sim.begin_step()
    assert sim.sensed_robots.tolist() == [0, 1, 2]
    sim.step()                                         # robot 1 starts inside: it arrives
    assert sim.sensed_robots is None and sim.status[1] == Status.ARRIVED
    sim.begin_step()
    assert sim.sensed_robots.tolist() == [0, 2]
    assert sim.sensed.positions.tolist() == [[1.0, 1.0], [1.0, 1.5]]


# --- a controller's command is checked unless its caller already did ---------------


class _Fixed:
    """A controller that commands ``value`` to every robot, holding ``finite_command``
    (the controller protocol's hook, swarmphys.core.swarm.controller)."""

    hook = "finite_command"

    def __init__(self, value, share: bool | None) -> None:
        self.value, self.share = value, share
        setattr(self, self.hook, None)

    def command(self, obs) -> np.ndarray:
        out = np.full((len(obs.positions), 2), self.value)
        if self.share is not None:
            setattr(self, self.hook, out if self.share else out.copy())
        return out


class _OldFixed(_Fixed):
    """The same, holding the hook under its old name, which is still read."""

    hook = "_finite_command"


@pytest.mark.parametrize("share", [None, False])
def test_a_non_finite_command_stops_the_run_unless_checked_is_that_very_array(share):
    from swarmphys.errors import SimulationError

    sc = load_scenario(Path(__file__).parents[2] / "scenarios" / "square9.yaml")
    for small_step in (True, False):
        sim = Simulation(sc, controller=lambda s: _Fixed(np.nan, share),
                         step="small" if small_step else "general")
        assert (sim.small is not None) is small_step
        with pytest.raises(SimulationError, match=r"step 1: robot 0: the controller "
                                                  r"commanded a non-finite velocity"):
            sim.step()
        assert sim.end_reason == "non_finite" and sim.steps == 0


@pytest.mark.parametrize("fixed", [_Fixed, _OldFixed])
def test_a_command_held_as_checked_goes_to_the_physics_unchecked(fixed):
    """The skip is real (only the physics' own check then stops a NaN), and a finite
    checked command gives the bits of the same command checked; under the hook's old
    name too."""
    from swarmphys.errors import SimulationError

    sc = load_scenario(Path(__file__).parents[2] / "scenarios" / "square9.yaml")
    sim = Simulation(sc, controller=lambda s: fixed(np.nan, True))
    with pytest.raises(SimulationError, match=r"step 1: robot 0: the physics made its "
                                              r"state non-finite"):
        sim.step()
    runs = [Simulation(sc, controller=lambda s, k=k: fixed(0.2, k)) for k in (None, True)]
    for sim in runs:
        for _ in range(30):
            sim.step()
    assert runs[0].positions.tobytes() == runs[1].positions.tobytes()
    assert getattr(runs[1].controller, fixed.hook) is runs[1].last_scan.command
