"""World's cached batch state always equals what the pymunk bodies hold."""

import numpy as np
from scenario_helpers import explicit, simulation

from swarmphys import Status
from swarmphys.core.end_rules import Stall


def body_state(sim):
    w = sim.world
    pos = np.array([tuple(b.position) if w.in_world[i] else (np.nan, np.nan)
                    for i, b in enumerate(w.bodies)])
    vel = np.array([tuple(b.velocity) if w.in_world[i] and w.joints[i] is not None
                    else (0.0, 0.0) for i, b in enumerate(w.bodies)])
    return pos, vel


def test_cached_state_follows_steps_stops_and_removals():
    sim = simulation(robots=explicit((1.0, 1.0), (1.0, 1.5), (2.0, 1.0), (3.3, 1.0)),
                     behaviors={"move_to_goal": {"weight": 1.0}},
                     faults=[{"step": 3, "robot": 1, "kind": "fail"}],
                     target={"center": [3.5, 1.0], "radius": 0.3, "on_arrival": "remove"})
    for _ in range(8):
        sim.step()
        pos, vel = body_state(sim)
        np.testing.assert_array_equal(sim.world.positions(), pos)
        np.testing.assert_array_equal(sim.world.velocities(), vel)
    assert sim.status[1] == Status.FAILED and sim.status[3] == Status.ARRIVED
    assert np.isnan(sim.world.positions()[3]).all()
    assert np.isfinite(sim.world.positions()[1]).all()


def test_stall_history_is_kept_only_when_a_stall_can_end_the_run():
    short = simulation(max_steps=20, stall={"steps": 20, "distance": 0.01})
    assert not any(isinstance(r, Stall) for r in short.end_rules.rules)
    short.run()
    assert short.end_reason == "max_steps" and short.steps == 20
    long = simulation(max_steps=40, stall={"steps": 10, "distance": 0.01})
    long.run()
    assert long.end_reason == "stall" and long.steps == 10    # a lone robot that never moves
