"""Drives (``robots.drive``): the (v, ω) rule against hand-computed numbers, and the
kinematics of unicycle and differential robots in both contact models."""

import math

import numpy as np
import pytest

from swarmphys import Simulation, scenario_from_data
from swarmphys.core.physics.drive import DriveParams
from swarmphys.core.physics.world import build_world, torque_limit
from swarmphys.spec.seeding import generator

UNICYCLE = {"type": "unicycle", "max_angular_speed": 1.0, "heading_gain": 2.0}
DIFFERENTIAL = {"type": "differential", "wheel_base": 0.2, "heading_gain": 4.0}


def _params(drive: dict, max_speed: float = 1.0) -> DriveParams:
    sc = scenario_from_data({"robots": {"count": 1, "max_speed": max_speed, "drive": drive}})
    return DriveParams.of(sc.robots, 1)


@pytest.mark.slow
@pytest.mark.parametrize("velocity, heading, v, w", [
    ((0.5, 0.0), 0.0, 0.5, 0.0),                       # straight ahead
    ((0.0, 0.5), 0.0, 0.0, 1.0),                       # Δθ = π/2: cos 0, ω = 2·π/2 → limit 1
    ((-1.0, 0.0), 0.0, 0.0, 1.0),                      # behind: Δθ = +π, turns left in place
    ((0.4, 0.4), math.pi / 2, 0.4, -1.0),             # Δθ = −π/4: |V| = 0.5657, × cos = 0.4
    ((1.0, 0.0), 6 * math.pi + 0.1, 0.9950041653, -0.2),  # heading wrapped: Δθ = −0.1
    ((0.0, 0.0), 1.0, 0.0, 0.0),                       # no command: stand, keep the heading
])
def test_unicycle_rule_by_hand(velocity, heading, v, w):
    got_v, got_w = _params(UNICYCLE).commands(np.array([0]), np.array([velocity]),
                                              np.array([heading]))
    assert got_v[0] == pytest.approx(v, abs=1e-9) and got_w[0] == pytest.approx(w, abs=1e-9)


@pytest.mark.parametrize("velocity, heading, v, w", [
    # Δθ = −0.5: v = cos 0.5 = 0.8775825619, ω = 4·(−0.5) = −2; wheels 1.0775825619 (clipped
    # to 1) and 0.6775825619: v = 0.8387912809, ω = (0.6775825619 − 1) / 0.2
    ((1.0, 0.0), 0.5, 0.8387912809, -1.6120871905),
    # equal wheel speeds: Δθ = 0, both wheels 0.3
    ((0.0, 0.3), math.pi / 2, 0.3, 0.0),
    # behind: v = 0, ω = 4π → the wheels' bound 2 · 1 / 0.2 = 10 → wheels ∓1: ω = 10
    ((-0.2, 0.0), 0.0, 0.0, 10.0),
])
def test_differential_rule_by_hand(velocity, heading, v, w):
    got_v, got_w = _params(DIFFERENTIAL).commands(np.array([0]), np.array([velocity]),
                                                  np.array([heading]))
    assert got_v[0] == pytest.approx(v, abs=1e-9) and got_w[0] == pytest.approx(w, abs=1e-9)


def test_differential_max_angular_speed_below_the_wheels():
    p = _params({**DIFFERENTIAL, "max_angular_speed": 0.5})
    _, w = p.commands(np.array([0]), np.array([(-0.2, 0.0)]), np.array([0.0]))
    assert w[0] == 0.5
    assert _params(DIFFERENTIAL, max_speed=0.3).max_omega[0] == pytest.approx(3.0)  # 2·0.3/0.2


def test_torque_limit_is_the_force_at_the_wheels():
    for drive, arm in ((UNICYCLE, 0.1), (DIFFERENTIAL, 0.1), ({**DIFFERENTIAL,
                                                               "wheel_base": 0.05}, 0.025)):
        sc = scenario_from_data({"robots": {"count": 1, "radius": 0.1, "max_force": 8.0,
                                            "drive": drive}})
        assert torque_limit(sc.robots, DriveParams.of(sc.robots, 1), 0) == pytest.approx(8 * arm)


def _lone(drive: dict, target, contacts: str = "rigid", start=(1.0, 3.0), **robots):
    """One robot heading along +x in an empty arena, driven only toward ``target``."""
    return scenario_from_data({
        "dt": 0.1, "max_steps": 400, "arena": {"size": [8.0, 6.0], "walls": False},
        "physics": {"contacts": contacts},
        "robots": {"count": 1, "formation": {"type": "explicit", "positions": [list(start)]},
                   "max_speed": 0.5, "drive": drive, **robots},
        "target": {"center": list(target), "radius": 0.2, "on_arrival": "stop"},
        "behaviors": {"move_to_goal": {"weight": 1.0, "speed": 0.5}},
        "stall": {"steps": 400}})


def _follow(sc):
    """Run ``sc``; per step the heading, the velocity and the position of robot 0."""
    sim = Simulation(sc)
    th, vel, pos = [sim.world.headings()[0]], [sim.world.velocities()[0].copy()], \
        [sim.positions[0].copy()]
    while sim.step():
        if not sim.active[0]:
            break
        th.append(sim.world.headings()[0])
        vel.append(sim.world.velocities()[0].copy())
        pos.append(sim.positions[0].copy())
    return sim, np.array(th), np.array(vel), np.array(pos)


@pytest.mark.slow
@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
@pytest.mark.parametrize("drive", [UNICYCLE, DIFFERENTIAL])
def test_turning_robot_never_moves_sideways_nor_turns_too_fast(contacts, drive):
    # the target is behind and to the left: the robot turns in place, then drives an arc
    sc = _lone(drive, (0.5, 5.0), contacts)
    sim, th, vel, pos = _follow(sc)
    assert sim.arrival_step[0] > 0, "the robot never got to its target"
    lateral = -np.sin(th) * vel[:, 0] + np.cos(th) * vel[:, 1]
    forward = np.cos(th) * vel[:, 0] + np.sin(th) * vel[:, 1]
    assert np.max(np.abs(lateral)) < 1e-9
    assert forward.min() > -1e-9 and forward.max() > 0.4  # no reverse; it did drive
    turned = np.abs(np.diff(th))
    limit = drive.get("max_angular_speed", 2 * 0.5 / 0.2) * sc.dt
    assert turned.max() <= limit * (1 + 1e-9)
    assert th[-1] > 1.5  # it did turn (the goal is at 116° from the start)
    # the path is not a straight line: it bends
    chord = pos[-1] - pos[0]
    u = chord / np.linalg.norm(chord)
    off = np.abs(u[0] * (pos[:, 1] - pos[0, 1]) - u[1] * (pos[:, 0] - pos[0, 0]))
    assert off.max() > 0.05


@pytest.mark.slow
@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
def test_differential_with_equal_wheels_goes_straight(contacts):
    sim, th, vel, pos = _follow(_lone(DIFFERENTIAL, (6.0, 3.0), contacts))
    assert sim.arrival_step[0] > 0
    assert np.all(th == 0.0) and np.all(pos[:, 1] == 3.0)
    assert np.all(np.diff(pos[:, 0]) > 0)


def test_unicycle_speeds_up_along_its_heading_only_up_to_max_speed():
    _, th, vel, _ = _follow(_lone(UNICYCLE, (6.0, 3.0)))
    speed = np.hypot(*vel.T)
    assert speed.max() == pytest.approx(0.5, rel=1e-9) and speed.max() <= 0.5 + 1e-12


def _two(drive: dict, offset: float):
    """Robot 0 stands still; robot 1 drives into it from the left, ``offset`` m off-centre."""
    return scenario_from_data({
        "arena": {"size": [4.0, 4.0], "walls": False},
        "robots": {"count": 2, "formation": {"type": "explicit",
                                             "positions": [[2.0, 2.0], [1.4, 2.0 - offset]]},
                   "max_speed": 1.0, "friction": 0.8, "drive": drive},
        "behaviors": {"move_to_goal": {"weight": 0.0}}})


@pytest.mark.parametrize("drive", [UNICYCLE, DIFFERENTIAL])
def test_a_contact_pushes_and_turns_a_steered_robot(drive):
    sc = _two(drive, 0.12)
    world = build_world(sc, generator(sc.seed, "formation"))
    idx = np.array([0, 1])
    contact = False
    for _ in range(10):
        world.set_targets(idx, np.array([[0.0, 0.0], [1.0, 0.0]]))
        world.step(sc.dt / 20, 20)
        p = world.positions()
        contact |= np.hypot(*(p[0] - p[1])) <= 2 * sc.robots.radius + 1e-3
    assert contact
    p, th = world.positions(), world.headings()
    assert p[0, 0] > 2.02  # pushed along +x although it drives nowhere
    assert abs(th[0]) > 0.01  # the off-centre contact's friction turned it
    assert p[0, 1] > 2.0  # and it slid sideways: a contact may do that


def test_steered_runs_are_deterministic():
    sc = scenario_from_data({**_two(UNICYCLE, 0.0).to_data(), "max_steps": 200,
                             "behaviors": {"move_to_goal": {"weight": 1.0},
                                           "avoid_collision": {"weight": 1.0}}})
    a, b = Simulation(sc).run(), Simulation(sc).run()
    assert np.array_equal(a.positions, b.positions, equal_nan=True)
    assert np.array_equal(a.world.headings(), b.world.headings(), equal_nan=True)


def test_holonomic_default_keeps_the_data_and_hash():
    plain = scenario_from_data({})
    explicit = scenario_from_data({"robots": {"drive": {"type": "holonomic"}}})
    assert "drive" not in plain.to_data()["robots"]
    assert plain.digest() == explicit.digest()
    steered = scenario_from_data({"robots": {"drive": UNICYCLE}})
    assert steered.to_data()["robots"]["drive"]["type"] == "unicycle"
    assert steered.digest() != plain.digest()
    assert scenario_from_data(steered.to_data()) == steered
    world = build_world(plain, generator(0, "formation"))
    assert not world.steered and all(g is None for g in world.gears)


def test_the_small_swarm_step_leaves_steered_robots_to_the_general_step():
    from swarmphys import load_scenario
    from swarmphys.core.paths.small import refusal

    assert Simulation(load_scenario("paper/square9")).small is not None
    for name in ("paper/square9_unicycle", "paper/square9_differential"):
        sim = Simulation(load_scenario(name))
        assert sim.small is None and refusal(sim) == "robots.drive (not modelled here)"
