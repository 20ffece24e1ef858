"""What each compiled path does when pymunk's events disagree with the kernel's
(docs/reference/model.md, "A rejected replay"): the whole run hands the run back to
the general step, the compiled step raises, and a batch, which never replays, reports
the kernel's numbers. The disagreement is made by nudging one of the kernel's event
speeds before the check, as a twin that found a contact pymunk did not would."""

import numpy as np
import pytest

from swarmphys import Simulation, load_scenario, run_batch
from swarmphys.core.paths import whole_run
from swarmphys.errors import SimulationError
from swarmphys.output.report import TIMING_FIELDS, build_report

SETS = ["behaviors.avoid_collision.weight=9.5", "behaviors.move_to_goal.weight=2.0",
        "max_steps=300"]


def scenario():
    """A Table 2 cell whose first 300 steps have robot–robot events (replayed)."""
    return load_scenario("paper/calibrated_kinematic", SETS)


def pinned(report: dict) -> dict:
    return {k: v for k, v in report.items() if k not in TIMING_FIELDS + ("step_path",)}


def run(sc, step: str = "auto") -> tuple[Simulation, list]:
    rows = []
    sim = Simulation(sc, step=step, record_trajectory=True, event_sink=rows.extend)
    sim.run()
    return sim, rows


@pytest.fixture
def rejecting(monkeypatch):
    """The replay sees kernel events that pymunk did not find: the first event's normal
    speed nudged by 1e-9 m/s. Returns the replays' answers."""
    real, answers = whole_run._replay, []

    def replay(sim, inputs, res):
        res.ev_float[0, 2] += 1e-9
        answers.append(real(sim, inputs, res))
        return answers[-1]

    monkeypatch.setattr(whole_run, "_replay", replay)
    return answers


def test_without_a_disagreement_the_replay_confirms_and_the_run_stays_compiled(monkeypatch):
    real, answers = whole_run._replay, []
    monkeypatch.setattr(whole_run, "_replay",
                        lambda *a: (answers.append(real(*a)), answers[-1])[1])
    sim, _ = run(scenario())
    assert answers == [True] and sim.step_path == "compiled"


def test_the_whole_run_hands_a_rejected_run_to_the_general_step(rejecting):
    sc = scenario()
    before = whole_run.fallbacks[0]
    sim, rows = run(sc)
    assert rejecting == [False]
    assert whole_run.fallbacks[0] == before + 1
    assert sim.step_path == "general"
    general, general_rows = run(sc, "general")
    assert pinned(build_report(sim)) == pinned(build_report(general))
    assert rows == general_rows and len(rows) >= 5
    assert sim.collisions.events == general.collisions.events
    for k in ("positions", "status", "leader", "readings"):
        assert np.array_equal(np.array(getattr(sim.trajectory, k)),
                              np.array(getattr(general.trajectory, k)), equal_nan=True)


def test_the_compiled_step_raises_at_a_rejected_step(monkeypatch):
    real = whole_run._signature
    monkeypatch.setattr(whole_run, "_signature",
                        lambda ev: (*real(ev)[:4], real(ev)[4] + 1e-9, real(ev)[5]))
    sim = Simulation(scenario(), step="compiled")
    before = whole_run.fallbacks[0]
    with pytest.raises(SimulationError, match="different contacts"):
        while sim.step():
            pass
    assert whole_run.fallbacks[0] == before + 1
    assert sim.collisions.events   # it raised at the first step with an event


def test_a_batch_never_replays_and_reports_the_kernels_numbers(rejecting):
    sc = scenario()
    got = run_batch([sc, sc.model_copy(update={"seed": 2})])
    assert rejecting == []   # no replay, so nothing to reject
    assert [r["step_path"] for r in got] == ["compiled", "compiled"]
    want = [build_report(Simulation(s, step="general").run())
            for s in (sc, sc.model_copy(update={"seed": 2}))]
    assert [pinned(r) for r in got] == [pinned(r) for r in want]
    assert all(r["collisions"]["robot_robot"]["events"] for r in got)
