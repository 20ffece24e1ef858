"""Gymnasium conventions: the registered ids pass ``check_env`` with warnings as
errors (every render mode, through the spec), observation bounds are finite where
something bounds them and hold over whole episodes (docs/guide/learning.md)."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from swarmphys import load_scenario  # noqa: E402
from swarmphys.envs import SwarmEnv, env_id, parallel_env  # noqa: E402
from swarmphys.envs.observations import position_box, speed_bound  # noqa: E402
from swarmphys.spec import catalog  # noqa: E402

BIG = {"crowd1000", "crowd10000", "crowd1000_unicycle"}
"""Built-ins whose construction alone takes seconds (thousands of robots): slow tier."""

def _ids():
    for name in catalog.names():
        marks = [pytest.mark.slow] if name in BIG else []
        yield pytest.param(name, marks=marks, id=name)


@pytest.mark.slow
@pytest.mark.parametrize("name", list(_ids()))
def test_every_registered_id_passes_check_env_with_warnings_as_errors(name, monkeypatch,
                                                                      strict_check_env):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # "human" draws into no real window
    env = gym.make(env_id(name), max_steps=30)
    assert env.spec.id == env_id(name) and env.spec.kwargs["scenario"] == name
    # warnings are errors (conftest.INFINITE_BOUND: the one named exemption); the
    # render check remakes the env through its spec in each of metadata["render_modes"]
    infinite = strict_check_env(env.unwrapped)
    sc = load_scenario(name)
    # the exemption is used only where a bound is truly missing
    assert infinite == (sc.physics.contacts == "rigid")
    if infinite:
        assert np.isinf(speed_bound(sc))


def test_gym_make_square9_is_the_swarm_env_of_square9():
    env = gym.make("swarmphys/square9-v0")
    assert isinstance(env.unwrapped, SwarmEnv)
    assert env.unwrapped.core.scenario.name == load_scenario("square9").name
    obs, _ = env.reset(seed=5)
    ref, _ = SwarmEnv("square9").reset(seed=5)
    assert obs.tobytes() == ref.tobytes()
    assert gym.make("swarmphys/paper-square9_kinematic-v0").unwrapped.core.scenario \
        .physics.contacts == "kinematic"


def test_kinematic_bounds_are_finite_and_hold_over_a_whole_episode():
    # kinematic robots cross nothing faster than max_speed: every term has a bound
    sc = load_scenario("paper/square9_kinematic", ["max_steps=400"])
    env = SwarmEnv(sc, observation=["lidar", "target", "leader", "velocity", "heading"])
    space = env.observation_space
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    v = sc.robots.max_speed
    lo, hi = position_box(sc)
    reach = v * sc.dt * 400
    np.testing.assert_allclose(lo, [-reach, -reach], rtol=1e-6)
    np.testing.assert_allclose(hi, [8.0 + reach, 6.0 + reach], rtol=1e-6)
    assert space.high[0, -4] == np.float32(v * (1 + 1e-9))  # velocity: max_speed
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=1)
    done = False
    while not done:
        assert space.contains(obs)
        obs, _, term, trunc, _ = env.step(rng.uniform(-1.5, 1.5, (sc.robots.count, 2)))
        done = term or trunc
    assert space.contains(obs)


def test_walled_rigid_positions_are_bounded_by_the_arena():
    sc = load_scenario("groups")
    lo, hi = position_box(sc)
    np.testing.assert_allclose(lo, [-0.15, -0.15])  # the largest radius of overlap
    np.testing.assert_allclose(hi, [8.15, 6.15])
    env = parallel_env(sc)
    target = env.core.layout.slices["target"]
    # goal − position: targets at x = 1.2 and 6.8; positions in [-0.15, 8.15]
    assert env.observation_space("west_0").high[target].tolist() == [
        pytest.approx(6.95), pytest.approx(6.95)]
