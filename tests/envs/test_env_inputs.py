"""What the environments refuse, and how: one action check for both envs, steps before
``reset``, ``evaluate``'s seeds, ``reset`` options and seeds, and copies
(docs/guide/learning.md, "Errors" and "Copies")."""

from __future__ import annotations

import copy
import pickle
import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from swarmphys import scenario_from_data  # noqa: E402
from swarmphys.envs import SwarmEnv, evaluate, parallel_env  # noqa: E402


def sc_small(**over):
    data = {"name": "small", "seed": 3, "max_steps": 60, "arena": {"size": [3.0, 2.0]},
            "robots": {"count": 3, "formation": {"type": "explicit", "positions": [
                [0.5, 0.5], [0.5, 1.0], [0.5, 1.5]]}},
            "target": {"center": [2.5, 1.0], "radius": 0.3},
            "stall": {"steps": 50, "distance": 0.01}}
    data.update(over)
    return scenario_from_data(data)


# --- one action check ---------------------------------------------------------------------

BAD_VALUES = {
    "complex": (np.array([0.5 + 1j, 0.0]), "complex values"),
    "text": (np.array(["0.5", "0.1"]), "text values"),
    "bool": (np.array([True, False]), "bool values"),
    "python complex": ([0.5j, 0.1], "complex values"),
    "objects": ([None, 0.1], "objects values"),
    "strings in a list": (["0.5", 0.1], "text values"),
}


@pytest.mark.parametrize("kind", list(BAD_VALUES))
def test_both_envs_refuse_the_same_non_real_actions(kind):
    bad, what = BAD_VALUES[kind]
    par = parallel_env(sc_small())
    par.reset(seed=1)
    good = {a: np.zeros(2) for a in par.agents}
    with pytest.raises(ValueError, match=rf"small: actions\['robot_1'\]: expected an array "
                                         rf"of shape \(2,\) of real numbers .*{what}"):
        par.step({**good, "robot_1": bad})
    assert par.sim.steps == 0  # nothing was stepped
    env = SwarmEnv(sc_small())
    env.reset(seed=1)
    rows = [np.zeros(2), bad, np.zeros(2)] if isinstance(bad, list) else \
        np.stack([np.zeros(2, bad.dtype), bad, np.zeros(2, bad.dtype)])
    with pytest.raises(ValueError, match=r"small: action: expected an array of shape "
                                         r"\(3, 2\) of real numbers"):
        env.step(rows)
    assert env.sim.steps == 0


def test_integer_and_float32_actions_are_taken_by_both():
    par = parallel_env(sc_small())
    par.reset(seed=1)
    par.step({"robot_0": np.array([1, 0]), "robot_1": np.array([0.5, 0.0], np.float32),
              "robot_2": [0.25, 0.0]})
    v = par.scenario.robots.max_speed
    assert par.sim.command.tolist() == [[v, 0.0], [0.5 * v, 0.0], [0.25 * v, 0.0]]
    env = SwarmEnv(sc_small())
    env.reset(seed=1)
    env.step([[1, 0], [0, 1], [0, 0]])
    assert env.sim.command.tolist() == [[v, 0.0], [0.0, v], [0.0, 0.0]]


@pytest.mark.parametrize("actions", [[np.zeros(2)] * 3, np.zeros((3, 2)), None, 0.5])
def test_parallel_step_wants_a_dict(actions):
    env = parallel_env(sc_small())
    env.reset(seed=1)
    with pytest.raises(TypeError, match=r"small: actions: expected a dict of agent name"):
        env.step(actions)


def test_step_before_reset_says_reset_first():
    env = SwarmEnv(sc_small())
    with pytest.raises(ValueError, match=r"small: step: no episode has begun; call reset"):
        env.step(np.zeros((3, 2)))
    par = parallel_env(sc_small())
    with pytest.raises(ValueError, match=r"no episode has begun; call reset\(\) first"):
        par.step({a: np.zeros(2) for a in par.possible_agents})
    env.reset(seed=1)
    trunc = False
    while not trunc:  # a stall after 50 steps at rest
        *_, term, trunc, _ = env.step(np.zeros((3, 2)))
    assert env.sim.end_reason == "stall"
    with pytest.raises(ValueError, match="the episode has ended; call reset"):
        env.step(np.zeros((3, 2)))


# --- evaluate's seeds ---------------------------------------------------------------------

def _still(obs, sensed):
    return np.zeros((len(obs), 2))


@pytest.mark.parametrize("seeds, match", [([], "at least one seed"),
                                          ("12", "expected a list of whole numbers"),
                                          (3, "expected a list"),
                                          ([1, 2.5], "found 2.5"), ([True], "found True"),
                                          ([-1], "found -1")])
def test_evaluate_refuses_bad_seeds(seeds, match):
    with pytest.raises(ValueError, match=rf"seeds: .*{match}"):
        evaluate(_still, sc_small(max_steps=2), seeds)


def test_evaluate_takes_a_range_and_an_integer_array():
    a = evaluate(_still, sc_small(max_steps=2), range(2))
    b = evaluate(_still, sc_small(max_steps=2), np.array([0, 1]))
    assert a["seed"].tolist() == b["seed"].tolist() == [0, 1]


# --- reset: options and the np_random stream ------------------------------------------------

@pytest.mark.parametrize("make", [SwarmEnv, parallel_env])
def test_reset_options_are_refused_loudly_not_dropped(make):
    from swarmphys.envs import UnusedOptionsWarning

    env = make(sc_small())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(options={})  # empty: nothing to use, nothing said
        env.reset(options=None)
    with pytest.warns(UnusedOptionsWarning, match=r"small: reset: options .*'robots.count'"
                                                  r".* are not used"):
        env.reset(options={"robots.count": 5})
    assert env.sim.world.count == 3
    with pytest.raises(ValueError, match=r"small: reset: options: expected None or a dict"):
        env.reset(options=[("robots.count", 5)])


def _first_obs(env, **kw):
    obs, _ = env.reset(**kw)
    return np.stack(list(obs.values())) if isinstance(obs, dict) else obs


@pytest.mark.parametrize("make", [SwarmEnv, parallel_env])
def test_unseeded_resets_continue_the_np_random_stream(make):
    sc = sc_small(robots={"count": 3, "formation": {"type": "random", "region": [
        [0.3, 0.3], [1.2, 1.7]], "min_separation": 0.3}})
    env = make(sc)
    first = _first_obs(env)  # a fresh env's first reset is the scenario's own seed
    assert first.tobytes() == _first_obs(make(sc), seed=sc.seed).tobytes()
    a1, a2 = _first_obs(env, seed=9), _first_obs(env)
    b1, b2 = _first_obs(env, seed=9), _first_obs(env)
    assert a1.tobytes() == b1.tobytes() and a2.tobytes() == b2.tobytes()
    c = _first_obs(env)
    assert c.tobytes() != b2.tobytes()  # the stream went on: a new episode
    # the episode after reset(seed=9) has the seed drawn from np_random seeded with 9
    from gymnasium.utils import seeding

    drawn = int(seeding.np_random(9)[0].integers(0, 2**31 - 1))
    assert a2.tobytes() == _first_obs(make(sc), seed=drawn).tobytes()


# --- copies ---------------------------------------------------------------------------------

def _par_run(env, steps, rng):
    out = []
    for _ in range(steps):
        if not env.agents:
            break
        obs, rew, *_ = env.step({a: rng.uniform(-1, 1, 2) for a in env.agents})
        out.append((np.stack(list(obs.values())).tobytes(), tuple(rew.values())))
    return out


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_parallel_env_copied_mid_episode_goes_on_with_the_same_bits(how):
    sc = sc_small(max_steps=120, robots={"count": 3, "lidar": {"noise": 0.02},
                                         "formation": {"type": "explicit", "positions": [
                                             [0.5, 0.5], [0.5, 1.0], [0.5, 1.5]]}})
    env = parallel_env(sc)
    env.reset(seed=4)
    _par_run(env, 30, np.random.default_rng(1))
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    assert twin is not env and twin.sim is not env.sim
    assert twin.sim.steps == env.sim.steps == 30
    assert twin.agents == env.agents and twin.state().tobytes() == env.state().tobytes()
    a = _par_run(env, 200, np.random.default_rng(2))
    b = _par_run(twin, 200, np.random.default_rng(2))
    assert a == b and len(a) > 10
    assert twin.sim.positions.tobytes() == env.sim.positions.tobytes()


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_swarm_env_copied_goes_on_with_the_same_bits_and_stream(how):
    env = SwarmEnv(sc_small(max_steps=80))
    env.reset(seed=2)
    for _ in range(10):
        env.step(np.full((3, 2), 0.7))
    twin = copy.deepcopy(env) if how == "deepcopy" else pickle.loads(pickle.dumps(env))
    for _ in range(20):
        x = env.step(np.full((3, 2), 0.4))
        y = twin.step(np.full((3, 2), 0.4))
        assert x[0].tobytes() == y[0].tobytes() and x[1:4] == y[1:4]
    assert _first_obs(env).tobytes() == _first_obs(twin).tobytes()  # same np_random
    fresh = copy.deepcopy(SwarmEnv(sc_small()))  # never reset: still needs reset()
    with pytest.raises(ValueError, match="call reset"):
        fresh.step(np.zeros((3, 2)))


def test_a_lambda_reward_cannot_be_pickled_and_says_so():
    env = parallel_env(sc_small(), reward=lambda o: np.zeros(len(o.robots)))
    env.reset(seed=1)
    assert copy.deepcopy(env).sim.steps == 0  # deepcopy keeps the function itself
    with pytest.raises((pickle.PicklingError, AttributeError), match="lambda"):
        pickle.dumps(env)


@pytest.mark.parametrize("kwargs, match", [
    ({"observation": ["nope"]}, r"small: observation terms \['nope'\]"),
    ({"reward": {"nope": {}}}, r"small: reward\.nope: unknown reward term"),
    ({"max_steps": 0}, r"small: max_steps: expected a whole number"),
    ({"action": "wheels"}, r"small: action: expected 'velocity' or 'drive'"),
])
def test_environment_errors_name_the_scenario(kwargs, match):
    for make in (SwarmEnv, parallel_env):
        with pytest.raises(ValueError, match=match):
            make(sc_small(), **kwargs)


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_a_bad_reset_seed_names_the_scenario(seed):
    for make in (SwarmEnv, parallel_env):
        with pytest.raises(ValueError, match=r"small: seed: expected a whole number ≥ 0"):
            make(sc_small()).reset(seed=seed)


def test_a_failing_step_names_the_scenario():
    from swarmphys import SimulationError

    env = parallel_env(sc_small(), residual=True)
    env.reset(seed=1)
    # the behaviors' sum (residual mode) turns non-finite: the Simulation stops the run
    env.core.policy.base.command = lambda obs: np.full((len(obs.positions), 2), np.nan)
    with pytest.raises(SimulationError, match=r"^small: step 1: robot 0: the controller "
                                              r"commanded a non-finite velocity"):
        env.step({a: np.zeros(2) for a in env.agents})


def test_the_actions_kept_for_copies_are_bounded(monkeypatch):
    import swarmphys.envs._core as core

    monkeypatch.setattr(core, "HISTORY_LIMIT", 3 * 3 * 2 * 8)  # three steps of 3 robots
    env = SwarmEnv(sc_small(max_steps=60))
    env.reset(seed=1)
    for _ in range(3):
        env.step(np.zeros((3, 2)))
    assert copy.deepcopy(env).sim.steps == 3  # within the bound: copied
    env.step(np.zeros((3, 2)))
    assert not env.core.copyable  # the fourth step's actions went past it
    with pytest.raises(TypeError, match=r"small: this episode cannot be copied: its actions "
                                        r"so far outgrew"):
        copy.deepcopy(env)
    env.reset(seed=1)  # a new episode records again
    assert copy.deepcopy(env).sim.steps == 0
