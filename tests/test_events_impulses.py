"""The Python post_solve runs only while a begun contact waits for its impulse;
events come out exactly as with post_solve on for every touching pair."""

from pathlib import Path

from swarmphys import Simulation, load_scenario
from swarmphys.core.events import CollisionRecorder

SQUARE9 = Path(__file__).resolve().parent.parent / "scenarios" / "square9.yaml"


def events():
    sc = load_scenario(SQUARE9, ["behaviors.avoid_collision.weight=6",
                                 "behaviors.move_to_goal.weight=3", "max_steps=600"])
    sim = Simulation(sc)
    return [vars(e) for e in sim.run().collisions.events], sim


def test_impulses_equal_with_post_solve_always_on(monkeypatch):
    fast, sim = events()
    assert not sim.collisions.watching_impulses       # switched off again once resolved
    assert sum(e["impulse"] > 0 for e in fast) > 10

    # the reference: once switched on (at the first begin), post_solve never goes off
    monkeypatch.setattr(CollisionRecorder, "keep_watching_impulses", True)
    slow, _ = events()
    assert slow == fast
