"""``robots.formation.heading`` (SPEC §5): the start heading, per group; 0 keeps every
number (the scenario hash and the golden runs, tests/test_golden.py)."""

import math

import numpy as np
import pytest

from swarmphys import Simulation, load_scenario, scenario_from_data


def one_robot(heading=None, drive=None, contacts="rigid", lidar=None):
    formation = {"type": "explicit", "positions": [[3.0, 1.5]]}
    if heading is not None:
        formation["heading"] = heading
    robots = {"count": 1, "formation": formation, "max_speed": 0.3,
              "lidar": lidar or {"rays": 4, "range": 0.5}}
    if drive:
        robots["drive"] = drive
    return scenario_from_data({
        "name": "one", "arena": {"size": [4.0, 3.0]}, "robots": robots,
        "physics": {"contacts": contacts},
        "target": {"center": [0.5, 1.5], "radius": 0.2},   # due west
        "behaviors": {"move_to_goal": {"weight": 1.0, "speed": 0.3}}})


def test_default_heading_keeps_the_hash_and_the_start():
    sc = load_scenario("square9")
    same = load_scenario("square9", ["robots.formation.heading=0"])
    assert sc.digest() == same.digest()
    assert "heading" not in sc.to_data()["robots"]["formation"]
    np.testing.assert_array_equal(Simulation(sc).world.headings(), np.zeros(9))


@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
def test_a_westbound_unicycle_facing_west_drives_at_once(contacts):
    """Facing its target (heading π), a unicycle drives off at once; facing away (0) it
    turns first: after 2 steps (0.2 s, ω ≤ 1 rad/s) it has not moved west."""
    drive = {"type": "unicycle", "max_angular_speed": 1.0}
    west = Simulation(one_robot(math.pi, drive, contacts))
    east = Simulation(one_robot(None, drive, contacts))
    assert west.world.headings()[0] == pytest.approx(math.pi)
    assert east.world.headings()[0] == 0.0
    for sim in (west, east):
        sim.step()
        sim.step()
    assert west.positions[0, 0] < 3.0 - 0.03      # ≈ 2 steps × 0.1 s × 0.3 m/s = 0.06 m
    assert east.positions[0, 0] > 3.0 - 1e-3
    assert west.positions[0, 1] == pytest.approx(1.5, abs=1e-6)


def test_heading_turns_a_robot_frame_lidar():
    """4 robot-frame rays, ray 0 along the heading; an obstacle 0.2 m west of the robot's
    surface: facing west (π) ray 0 reads it, facing east ray 2 does."""
    lidar = {"rays": 4, "range": 0.5, "frame": "robot"}

    def readings(heading):
        sc = one_robot(heading, lidar=lidar)
        sc = scenario_from_data({**sc.to_data(), "obstacles": [
            {"type": "circle", "center": [2.5, 1.5], "radius": 0.2}]})
        sim = Simulation(sc)
        sim.step()
        return sim.last_scan.readings[0]

    facing_west, facing_east = readings(math.pi), readings(0.0)
    # robot surface at x 2.9, obstacle's east edge at 2.7: 0.2 m (minus the step's motion)
    assert np.isfinite(facing_west[0]) and not np.isfinite(facing_west[2])
    assert np.isfinite(facing_east[2]) and not np.isfinite(facing_east[0])
    assert facing_west[0] == pytest.approx(facing_east[2])


def test_each_group_has_its_own_heading():
    sc = load_scenario("groups", ["robots.0.formation.heading=1.5",
                                  "robots.1.formation.heading=-2.0"])
    h = Simulation(sc).world.headings()
    np.testing.assert_array_equal(h, [1.5] * 6 + [-2.0] * 4)


def test_heading_out_of_range_is_refused():
    from swarmphys import ScenarioError

    with pytest.raises(ScenarioError, match="heading"):
        load_scenario("square9", ["robots.formation.heading=100"])
