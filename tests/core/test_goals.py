"""Each robot's own goal and waypoints, with arrival per robot (issue 15 item 3)."""

import numpy as np
import pytest
from scenario_helpers import BASE, merge

from swarmphys import Simulation, scenario_from_data
from swarmphys.core.swarm.status import Status

WAYPOINTS = [[3.0, 1.0], [3.0, 3.0], [1.0, 3.0]]


def _one(position, **extra) -> dict:
    return {"count": 1, "formation": {"type": "explicit", "positions": [list(position)]},
            "max_speed": 0.5, **extra}


def _scenario(robots, **extra):
    return scenario_from_data(merge(BASE, {
        "arena": {"size": [4.0, 4.0], "walls": False}, "max_steps": 600, "robots": robots,
        "target": {"center": [3.5, 3.5], "radius": 0.15, "on_arrival": "stop"},
        "behaviors": {"move_to_goal": {"weight": 1.0, "speed": 0.5}}, **extra}))


def _run_logging_waypoints(sim):
    """(step, robot, waypoint index reached) each time a robot's index moves on."""
    log, before = [], sim.goals.index.copy()
    while sim.step():
        for i in np.flatnonzero(sim.goals.index != before):
            log.append((sim.steps, int(i), int(sim.goals.index[i])))
        before = sim.goals.index.copy()
    return log


@pytest.mark.slow
def test_a_robot_visits_its_waypoints_in_order_and_arrives_at_the_last():
    """The robot starts within the target radius of its last waypoint, (1, 1) → (1, 3)
    is not it; it must first reach (3, 1) and (3, 3)."""
    sim = Simulation(_scenario([_one((1.0, 3.0), waypoints=WAYPOINTS)]),
                     record_trajectory=True)
    log = _run_logging_waypoints(sim)
    assert [i for _, _, i in log] == [1, 2]
    path = sim.trajectory.arrays()["positions"][:, 0]
    for (step, _, _), wp in zip(log, WAYPOINTS):
        assert np.hypot(*(path[step] - wp)) <= 0.15       # moved on once within reach
        assert np.hypot(*(path[step - 1] - wp)) > 0.15
    assert sim.status[0] == Status.ARRIVED and sim.arrival_step[0] > log[-1][0]
    assert np.hypot(*(path[sim.arrival_step[0]] - WAYPOINTS[-1])) <= 0.15
    assert sim.end_reason == "all_done"


def test_each_robot_reaches_its_own_goal():
    """Three one-robot groups, each with its own target; with a leader per group each
    robot is its own leader and parks (``stop``) in its own target."""
    goals = [(3.5, 0.5), (0.5, 3.5), (2.0, 2.0)]
    robots = [_one(start, name=f"r{k}", target={"center": list(goal), "radius": 0.1,
                                                 "on_arrival": "stop"})
              for k, (start, goal) in enumerate(zip([(0.5, 0.5), (3.5, 3.5), (0.5, 2.0)],
                                                     goals))]
    sim = Simulation(_scenario(robots)).run()
    assert sim.end_reason == "all_done"
    assert (sim.status == Status.ARRIVED).all()
    for i, goal in enumerate(goals):
        assert np.hypot(*(sim.world.positions()[i] - goal)) <= 0.1


def test_robots_of_one_group_keep_their_own_place_in_the_waypoints():
    """Two robots of one group with a leader each (range 0.1 m: they hear nobody): the
    one that starts nearer the first waypoint moves on first; both visit all in order
    (``remove``: the first to arrive does not block the other)."""
    sc = _scenario([{"count": 2, "formation": {"type": "explicit",
                                                "positions": [[2.5, 1.0], [0.5, 1.0]]},
                     "max_speed": 0.5, "waypoints": WAYPOINTS}],
                   communication={"range": 0.1},
                   target={"center": [3.5, 3.5], "radius": 0.15, "on_arrival": "remove"})
    sim = Simulation(sc)
    log = _run_logging_waypoints(sim)
    per_robot = {i: [(s, k) for s, r, k in log if r == i] for i in (0, 1)}
    assert [k for _, k in per_robot[0]] == [1, 2] == [k for _, k in per_robot[1]]
    assert per_robot[0][0][0] < per_robot[1][0][0]
    assert (sim.status == Status.ARRIVED).all()
    assert sim.goals.current.tolist() == [WAYPOINTS[-1]] * 2


def test_a_revived_robot_starts_its_waypoints_again():
    sim = Simulation(_scenario([_one((2.9, 1.0), waypoints=WAYPOINTS)]))
    sim.step()
    assert sim.goals.index[0] == 1 and sim.goals.current[0].tolist() == WAYPOINTS[1]
    sim.revive(0, (1.0, 1.0))
    assert sim.goals.index[0] == 0 and sim.goals.current[0].tolist() == WAYPOINTS[0]
