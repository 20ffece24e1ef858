"""Groups, waypoints and steered drives in the learning environments: agents named by
group, each group observed with its own lidar and goal, a heading term, and (v, ω)
actions for unicycle and differential robots (docs/guide/learning.md, "Groups")."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import parallel_api_test  # noqa: E402

from swarmphys import Simulation, load_scenario, scenario_from_data  # noqa: E402
from swarmphys.core.swarm.controller import Controller  # noqa: E402
from swarmphys.envs import SwarmEnv, UnusedOptionsWarning, parallel_env  # noqa: E402
from swarmphys.output.report import build_report, deterministic_part  # noqa: E402

GROUPS = ["robots.0.max_speed=0.5", "robots.1.max_speed=0.25"]
"""Top speeds that are powers of two: action × top speed gives a command back bit for bit."""


def test_agents_are_named_by_group_and_lidars_padded():
    env = parallel_env("groups")
    assert env.possible_agents == [f"west_{j}" for j in range(6)] + [
        f"east_{j}" for j in range(4)]
    space = env.observation_space("west_0")
    assert space is env.observation_space("east_3") and space.shape == (16 + 6,)
    obs, _ = env.reset(seed=1)
    west, east = obs["west_0"], obs["east_0"]
    assert west[12:16].tolist() == [1.0] * 4  # 12 rays: the last 4 columns padded "nothing"
    # target − position: each group's own target (west → x 6.8, east → x 1.2)
    pos = env.sim.positions
    np.testing.assert_allclose(west[16:18], np.array([6.8, 3.0]) - pos[0], rtol=1e-6)
    np.testing.assert_allclose(east[16:18], np.array([1.2, 3.0]) - pos[6], rtol=1e-6)


@pytest.mark.slow
def test_parallel_api_test_on_groups():
    with pytest.warns(UnusedOptionsWarning):  # PettingZoo's dummy options probe
        parallel_api_test(parallel_env(load_scenario("groups", ["max_steps=150"])),
                          num_cycles=200)


def _group_commands(env, controllers, speeds):
    """The behaviors' commands of each group, as actions of its agents."""
    sensed = env.sim.sensed
    parts = sensed if isinstance(sensed, tuple) else (sensed,)
    robots = env.sim.sensed_robots
    rows = np.concatenate([c.command(p) / v for c, p, v in zip(controllers, parts, speeds)])
    return {env.possible_agents[i]: rows[k] for k, i in enumerate(robots)}


def test_each_groups_behaviors_as_actions_reproduce_the_run_report():
    sc = load_scenario("groups", GROUPS + ["max_steps=500"])
    ref = deterministic_part(build_report(Simulation(sc).run()))
    env = parallel_env(sc)
    ctl = [Controller(sc.group_view(k)) for k in range(2)]
    env.reset(seed=sc.seed)
    while env.agents:
        _, _, _, _, infos = env.step(_group_commands(env, ctl, [0.5, 0.25]))
    reports = [info["report"] for info in infos.values()]
    assert reports and all(r == ref for r in reports)
    assert ref["robots"]["arrived"] > 0


def _waypoint_robot(**over):
    data = {"name": "route", "seed": 0, "max_steps": 300, "arena": {"size": [4.0, 2.0]},
            "robots": {"count": 1, "max_speed": 0.5, "formation": {
                "type": "explicit", "positions": [[0.5, 1.0]]},
                "waypoints": [[1.5, 1.0], [2.5, 1.0], [3.0, 1.0]]},
            "target": {"center": [3.0, 1.0], "radius": 0.2},
            "physics": {"contacts": "kinematic"}}
    data.update(over)
    return scenario_from_data(data)


def test_waypoints_goal_is_observed_and_progress_sums_the_route():
    env = parallel_env(_waypoint_robot(), reward={"progress": {}})
    obs, _ = env.reset()
    np.testing.assert_allclose(obs["robot_0"][12:14], [1.0, 0.0])  # w0 − position
    total, seen = 0.0, []
    while env.agents:
        obs, rew, term, trunc, info = env.step({"robot_0": np.array([1.0, 0.0])})
        total += rew["robot_0"]
        if env.agents:
            seen.append(float(obs["robot_0"][12]) + float(env.sim.positions[0, 0]))
    assert info["robot_0"]["status"] == "arrived"
    # the route to go at the start: 1.0 to w0, then 1.0 and 0.5 m of legs, less the radius
    assert total == pytest.approx(1.0 + 1.0 + 0.5 - 0.2, abs=1e-9)
    assert {round(x, 5) for x in seen} == {1.5, 2.5, 3.0}  # each waypoint observed in turn


def _steered(drive, **over):
    data = {"name": "steer", "seed": 0, "max_steps": 50, "arena": {"size": [4.0, 4.0]},
            "robots": {"count": 1, "max_speed": 0.3, "drive": drive, "formation": {
                "type": "explicit", "positions": [[2.0, 2.0]]}},
            "target": {"center": [3.5, 3.5], "radius": 0.2},
            "physics": {"contacts": "kinematic"}}
    data.update(over)
    return scenario_from_data(data)


UNICYCLE = {"type": "unicycle", "max_angular_speed": 2.0, "heading_gain": 4.0}


@pytest.mark.slow
def test_drive_actions_are_forward_speed_and_turning_rate():
    env = parallel_env(_steered(UNICYCLE), action="drive",
                       observation=["target", "heading"])
    obs, _ = env.reset()
    assert obs["robot_0"][2:].tolist() == [1.0, 0.0]  # heading 0: (cos, sin)
    env.step({"robot_0": np.array([1.0, 0.0])})  # full speed ahead, no turn
    np.testing.assert_allclose(env.sim.positions[0], [2.0 + 0.3 * 0.1, 2.0], atol=1e-12)
    obs, *_ = env.step({"robot_0": np.array([0.0, 0.5])})  # turn at 1 rad/s, in place
    assert env.sim.world.headings()[0] == pytest.approx(0.1, abs=1e-12)
    np.testing.assert_allclose(env.sim.positions[0], [2.03, 2.0], atol=1e-12)
    np.testing.assert_allclose(obs["robot_0"][2:], [math.cos(0.1), math.sin(0.1)], rtol=1e-6)
    env.step({"robot_0": np.array([-0.5, 3.0])})  # reverse at 0.15; ω clipped to 2 rad/s
    th = 0.1 + 2.0 * 0.1  # kinematic: heading first, then the position along it
    np.testing.assert_allclose(env.sim.positions[0], [2.03 - 0.015 * math.cos(th),
                                                      2.0 - 0.015 * math.sin(th)], atol=1e-12)


@pytest.mark.slow
def test_differential_drive_actions_go_through_the_wheels():
    # b = 0.15 m: ω_max = 0.3 / 0.075 = 4 rad/s. Action (1, 1): v 0.3, ω 4 → wheels
    # 0.3 ∓ 0.3 = 0 and 0.6, clipped to 0.3 → v = 0.15 m/s, ω = 0.3 / 0.15 = 2 rad/s
    env = SwarmEnv(_steered({"type": "differential", "wheel_base": 0.15}), action="drive")
    env.reset()
    env.step(np.array([[1.0, 1.0]]))
    th = 2.0 * 0.1
    assert env.sim.world.headings()[0] == pytest.approx(th, abs=1e-12)
    np.testing.assert_allclose(env.sim.positions[0], [2.0 + 0.015 * math.cos(th),
                                                      2.0 + 0.015 * math.sin(th)], atol=1e-12)


def test_drive_actions_need_a_steered_robot_and_velocity_is_the_default():
    with pytest.raises(ValueError, match=r"steer: action='drive' .* every robot here is "
                                         r"holonomic"):
        parallel_env(_steered({"type": "holonomic"}), action="drive")
    with pytest.raises(ValueError, match="action: expected 'velocity' or 'drive'"):
        parallel_env(_steered(UNICYCLE), action="wheels")
    env = parallel_env(_steered(UNICYCLE))  # velocity: the drive's own rule steers
    env.reset()
    env.step({"robot_0": np.array([0.0, 1.0])})  # V straight up: Δθ = π/2 → turn, v = 0
    assert env.sim.world.headings()[0] == pytest.approx(2.0 * 0.1)
    np.testing.assert_allclose(env.sim.positions[0], [2.0, 2.0], atol=1e-12)


def test_swarm_env_takes_groups_with_one_row_per_robot(strict_check_env):
    env = SwarmEnv(load_scenario("groups", ["max_steps=40"]))
    assert env.observation_space.shape == (10, 22) and env.action_space.shape == (10, 2)
    assert strict_check_env(env, skip_render_check=True)  # rigid: velocity unbounded


def test_drive_actions_pass_the_libraries_checks(strict_check_env):
    from pettingzoo.test import parallel_seed_test

    sc = load_scenario("paper/square9_differential", ["max_steps=40"])
    env = SwarmEnv(sc, action="drive", observation=["lidar", "target", "heading"])
    assert strict_check_env(env, skip_render_check=True)  # rigid, open floor: unbounded
    kin = load_scenario("paper/square9_kinematic", [
        "max_steps=40", "robots.drive={type: unicycle, max_angular_speed: 2.0}"])
    assert not strict_check_env(SwarmEnv(kin, action="drive",
                                         observation=["lidar", "target", "heading"]),
                                skip_render_check=True)  # kinematic: every bound finite
    parallel_seed_test(lambda: parallel_env(load_scenario("groups", ["max_steps=60"])))
