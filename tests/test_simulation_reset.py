"""``Simulation.reset(seed)`` gives the same bits as a fresh ``Simulation``; the end
rules keep terminated apart from truncated; observers hear the phases in order."""

from pathlib import Path

import numpy as np
import pytest

from swarmphys import Simulation, load_scenario
from swarmphys.core.simulation import PHASES
from swarmphys.core.status import TERMINATED, TRUNCATED
from swarmphys.output.report import build_report, deterministic_part

ROOT = Path(__file__).resolve().parent.parent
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
