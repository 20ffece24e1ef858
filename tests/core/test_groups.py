"""Mixed groups (issue 15 item 3): ``robots:`` as a list, per-robot parameters in the
core, a leader per group or shared, per-group counts in the report and the events CSV."""

import csv
import json

import numpy as np
import pytest
from scenario_helpers import BASE, merge

from swarmphys import Simulation, load_scenario, scenario_from_data
from swarmphys.cli import main
from swarmphys.core.physics.world import build_world
from swarmphys.core.swarm.groups import Groups
from swarmphys.core.swarm.status import Status
from swarmphys.output.report import build_report, deterministic_part
from swarmphys.sensing.lidar import CastLidar, SegmentQueryLidar
from swarmphys.spec.seeding import generator

SQUARE9_STARTS = [[1.1, 3.4], [1.5, 3.4], [1.9, 3.4], [1.1, 3.0], [1.5, 3.0], [1.9, 3.0],
                  [1.1, 2.6], [1.5, 2.6], [1.9, 2.6]]
"""square9's grid (centre (1.5, 3), spacing 0.4), row-major from the top row."""


def _group(positions, **extra) -> dict:
    return {"count": len(positions),
            "formation": {"type": "explicit", "positions": [list(p) for p in positions]},
            **extra}


def _crossing(crash_speed=None, **extra) -> dict:
    """Two groups swapping sides head-on in a small arena: they collide."""
    west = _group([(0.5, 1.0), (0.5, 1.4), (0.5, 0.6)], name="west", radius=0.1,
                  max_speed=0.6, target={"center": [3.5, 1.0], "radius": 0.3})
    east = _group([(3.5, 1.0), (3.5, 1.5)], name="east", radius=0.2, mass=3.0,
                  max_speed=0.4, lidar={"rays": 8, "range": 0.4},
                  target={"center": [0.5, 1.0], "radius": 0.3})
    return merge(BASE, {"max_steps": 400, "robots": [west, east],
                        "behaviors": {"avoid_collision": {"weight": 1.0, "gain": 0.002},
                                      "move_to_goal": {"weight": 1.0, "speed": 0.5}},
                        "collisions": {"crash_speed": crash_speed}, **extra})


def test_robot_ids_run_over_the_groups_and_each_body_has_its_groups_parameters():
    sim = Simulation(scenario_from_data(_crossing()))
    w = sim.world
    assert w.groups.of.tolist() == [0, 0, 0, 1, 1]
    assert [s.radius for s in w.shapes] == [0.1, 0.1, 0.1, 0.2, 0.2]
    assert [b.mass for b in w.bodies] == [1.0, 1.0, 1.0, 3.0, 3.0]
    assert w.positions()[3].tolist() == [3.5, 1.0]
    assert [len(a) for a in (sim.lidars[0].angles, sim.lidars[1].angles)] == [12, 8]
    assert sim.readings.shape == (5, 12)         # padded to the widest lidar
    assert w.space.collision_slop == pytest.approx(0.01 * 0.1)


def test_a_lidar_sees_a_robot_of_another_group_at_that_robots_own_radius():
    """Robot 0 (r = 0.1) at (1, 1), robot 1 (r = 0.3) at (2, 1): ray 0 of robot 0 reads
    the gap 2 − 1 − 0.1 − 0.3 = 0.6 m; robot 1's ray 6 (of 12, along −x) the same."""
    sc = scenario_from_data(merge(BASE, {"robots": [
        _group([(1.0, 1.0)], radius=0.1, lidar={"rays": 12, "range": 1.0}),
        _group([(2.0, 1.0)], radius=0.3, lidar={"rays": 12, "range": 1.0})]}))
    sim = Simulation(sc)
    pos = sim.world.positions()
    for make in (CastLidar, SegmentQueryLidar):
        for k, (me, ray) in enumerate(((0, 0), (1, 6))):
            g = sc.groups[k]
            got = make(g.lidar, g.radius).scan(sim.world, np.array([me]), pos[[me]])
            assert got[0, ray] == pytest.approx(0.6, abs=1e-12)
            assert np.isinf(np.delete(got[0], ray)).all()


def test_two_groups_give_per_group_counts_that_add_up_to_the_totals(tmp_path):
    path = tmp_path / "crossing.yaml"
    path.write_text(json.dumps(_crossing(crash_speed=0.3)) + "\n")
    report, events = tmp_path / "r.json", tmp_path / "e.csv"
    assert main(["run", str(path), "--headless", "--quiet", "--report", str(report),
                 "--events", str(events)]) == 0
    r = json.loads(report.read_text())
    groups = r["groups"]
    assert list(groups) == ["west", "east"]
    assert r["collisions_total"]["events"] > 0 and r["crashes"]  # the test means something
    for key in ("count", "arrived", "crashed", "failed", "active"):
        assert sum(g["robots"][key] for g in groups.values()) == r["robots"][key]
    for cat, counts in r["collisions"].items():
        for k in ("events", "episodes"):
            assert sum(g["collisions"][cat][k] for g in groups.values()) == counts[k]
    assert sum(g["crashes"] for g in groups.values()) == len(r["crashes"])
    # independently, from the events file and the arrival steps
    rows = list(csv.DictReader(events.open()))
    assert rows and set(rows[0]) >= {"group", "other_group"}
    for name, g in groups.items():
        first, last = g["ids"]
        mine = [row for row in rows if row["group"] == name]
        assert all(first <= int(row["robot"]) <= last for row in mine)
        assert g["collisions_total"]["events"] == len(mine)
        arrived = [a for a in r["arrival_steps"][first:last + 1] if a is not None]
        assert g["robots"]["arrived"] == len(arrived)
        assert g["last_arrival_step"] == (max(arrived) if arrived else None)
    between = [row for row in rows if row["category"] == "robot_robot"
               and row["group"] != row["other_group"]]
    assert r["collisions_between_groups"]["events"] == len(between) > 0
    assert all(row["other_group"] == "" for row in rows if row["category"] != "robot_robot")


@pytest.mark.slow
def test_a_list_of_one_group_runs_as_the_mapping_does():
    data = load_scenario("square9").to_data()
    one = scenario_from_data({**data, "robots": [data["robots"]]})
    a, b = Simulation(load_scenario("square9")).run(), Simulation(one).run()
    ra, rb = deterministic_part(build_report(a)), deterministic_part(build_report(b))
    assert "groups" in rb and "groups" not in ra
    for key in ("steps", "end_reason", "robots", "arrival_steps", "collisions", "mean_speed",
                "min_robot_separation", "leader_spread"):
        assert ra[key] == rb[key], key


@pytest.mark.slow
def test_square9_split_into_two_groups_of_the_same_robots_with_a_shared_leader_is_square9():
    """Groups of identical robots steered by one swarm leader are the same swarm: the
    per-group scan, controller and arrivals give square9's numbers bit for bit."""
    data = load_scenario("square9").to_data()
    data["robots"]["formation"] = {"type": "explicit", "positions": SQUARE9_STARTS}
    one = scenario_from_data(data)
    split = dict(data, leader={"type": "virtual", "scope": "swarm"}, robots=[
        {**data["robots"], "count": 4, "formation": {"type": "explicit",
                                                     "positions": SQUARE9_STARTS[:4]}},
        {**data["robots"], "count": 5, "formation": {"type": "explicit",
                                                     "positions": SQUARE9_STARTS[4:]}}])
    a = Simulation(one, record_trajectory=True).run()
    b = Simulation(scenario_from_data(split), record_trajectory=True).run()
    assert np.array_equal(a.trajectory.arrays()["positions"], b.trajectory.arrays()["positions"],
                          equal_nan=True)
    assert a.arrival_step.tolist() == b.arrival_step.tolist() and a.steps == b.steps > 0


def test_a_leader_per_group_is_its_groups_mean_and_a_shared_one_the_swarms():
    data = _crossing()
    pos = np.array([p for g in data["robots"] for p in g["formation"]["positions"]])
    for scope, want in (("group", [pos[:3].mean(axis=0)] * 3 + [pos[3:].mean(axis=0)] * 2),
                        ("swarm", [pos.mean(axis=0)] * 5)):
        sim = Simulation(scenario_from_data({**data, "leader": {"type": "virtual",
                                                                 "scope": scope}}))
        sim.begin_step()
        west, east = sim.sensed
        got = np.concatenate([west.leader, east.leader])
        assert np.allclose(got, want, rtol=0, atol=1e-12)


def test_a_leader_per_group_with_limited_communication_hears_only_its_group():
    """Robots 0 and 1 (west) are 0.4 m apart, robot 2 (east) 0.3 m from robot 1: with a
    range of 0.5 m robot 1 hears robot 2 but, its leader being its group's, ignores it."""
    data = merge(BASE, {"robots": [_group([(1.0, 1.0), (1.4, 1.0)]), _group([(1.7, 1.0)])],
                        "communication": {"range": 0.5}})
    sim = Simulation(scenario_from_data(data))
    sim.begin_step()
    west, east = sim.sensed
    assert west.leader.tolist() == [[1.2, 1.0], [1.2, 1.0]]
    assert east.leader.tolist() == [[1.7, 1.0]]


def test_a_groups_own_behaviors_replace_the_scenarios_for_its_robots():
    """West pulls to its goal; east has move_to_goal off and never moves."""
    data = _crossing()
    data["robots"][1]["behaviors"] = {"move_to_goal": {"weight": 0.0}}
    sim = Simulation(scenario_from_data(data))
    for _ in range(20):
        sim.step()
    pos = sim.world.positions()
    assert (pos[:3, 0] > 0.6).all()
    assert pos[3:].tolist() == [[3.5, 1.0], [3.5, 1.5]]
    assert build_report(sim)["groups"]["east"]["weights"] == {"move_to_goal": 0.0}


def test_groups_of_different_radii_give_the_minimum_gap_surface_to_surface():
    data = merge(BASE, {"max_steps": 1, "robots": [_group([(1.0, 1.0)], radius=0.1),
                                                   _group([(1.5, 1.0)], radius=0.3)]})
    sim = Simulation(scenario_from_data(data))
    sim.step()
    assert sim.metrics.min_separation == pytest.approx(0.1, abs=1e-12)


def test_the_groups_per_robot_arrays_follow_the_group_order():
    sc = scenario_from_data(_crossing())
    g = Groups.of_scenario(sc)
    assert g.names == ["west", "east"] and g.start.tolist() == [0, 3, 5]
    assert g.max_speed.tolist() == [0.6] * 3 + [0.4] * 2
    assert g.rows(1, np.array([0, 2, 3, 4])) == slice(2, 4)
    assert [t.center for t in g.targets] == [(3.5, 1.0), (0.5, 1.0)]


def test_an_arrived_robot_leaves_only_its_own_groups_count():
    data = _crossing()
    data["robots"][1]["formation"]["positions"] = [[0.5, 1.05 + 0.0], [3.5, 1.5]]
    data["robots"][0]["formation"]["positions"] = [[0.5, 0.3], [0.5, 1.7], [1.5, 1.0]]
    sim = Simulation(scenario_from_data(data))
    sim.step()
    # robot 3 (east) starts inside its own target; west's robots are far from theirs
    assert sim.status.tolist() == [Status.ACTIVE] * 3 + [Status.ARRIVED, Status.ACTIVE]
    r = build_report(sim)
    assert r["groups"]["east"]["robots"]["arrived"] == 1
    assert r["groups"]["west"]["robots"]["arrived"] == 0


def test_the_closing_rule_takes_groups_of_one_radius_and_mass():
    data = _crossing(physics={"substep_rule": "closing"})
    data["robots"][1].update(radius=0.1, mass=1.0)
    sim = Simulation(scenario_from_data(data))
    for _ in range(5):
        sim.step()
    assert sim.closing is not None and sim.closing.radius == 0.1 and sim.steps == 5


def test_each_group_scans_in_its_own_lidar_frame_and_field_of_view():
    """Robot 0 (world frame, all round) at (1, 1); robot 1 (robot frame, the 180° in front
    of its heading 0, i.e. +x) at (2, 1): robot 0 sees robot 1 on its ray 0 at
    2 − 1 − 0.1 − 0.1 = 0.8 m; robot 1 has robot 0 behind it and sees nothing."""
    half = float(np.pi / 2)
    sc = scenario_from_data(merge(BASE, {"robots": [
        _group([(1.0, 1.0)], lidar={"rays": 12, "range": 1.0}),
        _group([(2.0, 1.0)], lidar={"rays": 5, "range": 1.0, "frame": "robot",
                                    "angle_start": -half, "angle_end": half})]}))
    sim = Simulation(sc)
    sim.begin_step()
    world_frame, robot_frame = sim.sensed
    assert world_frame.headings is None and robot_frame.headings.tolist() == [0.0]
    assert world_frame.readings[0, 0] == pytest.approx(0.8, abs=1e-12)
    assert np.isinf(np.delete(world_frame.readings[0], 0)).all()
    assert np.isinf(robot_frame.readings).all()
    assert robot_frame.ray_angles.tolist() == pytest.approx([-half, -half / 2, 0, half / 2, half])


def test_random_obstacles_keep_clear_of_every_groups_target_and_waypoints():
    """40 random circles of diameter 0.2 m in a 4 × 2 m arena with keep_out 0.1 m: none
    closer than target radius + keep_out + 0.1 m to west's target, east's target or
    east's waypoint, nor than 0.2 + 0.1 + 0.1 m (the largest robot radius) to a robot."""
    data = _crossing(obstacles=[{"random": {"count": 40, "size": 0.2, "keep_out": 0.1}}])
    data["robots"][1]["waypoints"] = [[2.0, 0.4], [0.5, 1.0]]
    sim = Simulation(scenario_from_data(data))
    centres = np.array([s.offset for s in sim.world.obstacle_shapes[0]])
    assert len(centres) == 40
    for point in ((3.5, 1.0), (0.5, 1.0), (2.0, 0.4)):
        assert (np.hypot(*(centres - point).T) >= 0.3 + 0.1 + 0.1 - 1e-12).all()
    starts = sim.world.positions()
    d = np.hypot(*(centres[:, None, :] - starts[None, :, :]).transpose(2, 0, 1))
    assert (d >= 0.2 + 0.1 + 0.1 - 1e-12).all()


def test_each_group_drives_with_its_own_drive_and_an_added_robot_with_the_last_groups():
    """West holonomic, east differential (b = 0.3 m, max_speed 0.4 m/s: ω ≤ 0.4/0.15
    = 8/3 rad/s; gear torque 10 N × 0.15 m = 1.5 N·m)."""
    data = _crossing()
    data["robots"][1]["drive"] = {"type": "differential", "wheel_base": 0.3}
    sim = Simulation(scenario_from_data(data))
    w = sim.world
    assert w.steered
    assert w.drive.kind.tolist() == [0, 0, 0, 2, 2]
    assert w.drive.max_omega[3:].tolist() == pytest.approx([8 / 3, 8 / 3])
    assert [g is None for g in w.gears] == [True, True, True, False, False]
    assert [g.max_force for g in w.gears[3:]] == pytest.approx([1.5, 1.5])
    for _ in range(20):
        sim.step()
    th, vel = w.headings(), w.velocities()
    assert np.all(th[:3] == 0.0)                 # holonomic robots do not turn
    lateral = -np.sin(th[3:]) * vel[3:, 0] + np.cos(th[3:]) * vel[3:, 1]
    assert np.max(np.abs(lateral)) < 1e-9       # differential ones drive along their heading
    assert np.all(np.cos(th[3:]) < -0.9)    # turned toward their target, west
    w = build_world(sim.scenario, generator(sim.scenario.seed, "formation"))
    i = w.add((2.0, 0.3))      # a world of one's own: a Simulation's refuses add
    assert w.drive.kind[i] == 2 and w.gears[i] is not None and w.shapes[i].radius == 0.2
