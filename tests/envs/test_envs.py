"""The learning interface: PettingZoo's and Gymnasium's own checks, and what the
observations, rewards, terminations and truncations mean (docs/guide/learning.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, render_test  # noqa: E402
from pettingzoo.utils.conversions import parallel_to_aec  # noqa: E402

from swarmphys import Simulation, load_scenario, scenario_from_data  # noqa: E402
from swarmphys.core.swarm.controller import Controller  # noqa: E402
from swarmphys.envs import SwarmEnv, UnusedOptionsWarning, parallel_env, register_reward  # noqa: E402
from swarmphys.output.report import build_report, deterministic_part  # noqa: E402


def small(**over) -> dict:
    """Three robots in a 3 m × 2 m walled arena, target on the right."""
    data = {
        "name": "small", "seed": 3, "max_steps": 400,
        "arena": {"size": [3.0, 2.0]},
        "robots": {"count": 3, "formation": {"type": "random", "region": [[0.3, 0.3],
                                                                          [1.2, 1.7]],
                                             "min_separation": 0.3}},
        "target": {"center": [2.5, 1.0], "radius": 0.3},
        "stall": {"steps": 50, "distance": 0.01},
    }
    for k, v in over.items():
        data[k] = v
    return data


def sc_small(**over):
    return scenario_from_data(small(**over))


def one_robot(x=1.0, y=1.0, **over):
    return scenario_from_data(small(robots={"count": 1, "formation": {
        "type": "explicit", "positions": [[x, y]]}}, **over))


# --- the libraries' own checks ------------------------------------------------------------

def _options_probe():
    """PettingZoo's parallel_api_test resets with a dummy ``options={"options": 1}`` to
    check the signature; the env says it does not use it (UnusedOptionsWarning), which
    is the one warning expected here."""
    return pytest.warns(UnusedOptionsWarning, match=r"\{'options': 1\} are not used")


def test_parallel_api_test():
    with _options_probe():
        parallel_api_test(parallel_env(sc_small()), num_cycles=1000)


def test_parallel_api_test_keep_finished():
    with _options_probe():
        parallel_api_test(parallel_env(sc_small(), keep_finished=True), num_cycles=1000)


def test_parallel_seed_test():
    parallel_seed_test(lambda: parallel_env(sc_small(max_steps=100)))


def test_aec_api_test():
    api_test(parallel_to_aec(parallel_env(sc_small(max_steps=200))), num_cycles=1000)


def test_render_test(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # "human" draws into no real window
    render_test(lambda render_mode=None: parallel_to_aec(
        parallel_env(sc_small(max_steps=20), render_mode=render_mode)))


def test_check_env_swarm_env(strict_check_env):
    # warnings are errors, but for the infinite velocity bound of rigid robots, named and
    # justified in conftest.INFINITE_BOUND (test_gym_ids checks every render mode)
    env = SwarmEnv(sc_small(max_steps=60))
    assert np.isinf(env.observation_space.high[:, -2:]).all()  # velocity: rigid
    assert np.isfinite(env.observation_space.high[:, :-2]).all()  # the rest: bounded
    assert strict_check_env(env, skip_render_check=True)
    kinematic = SwarmEnv(sc_small(max_steps=60, physics={"contacts": "kinematic"}))
    assert not strict_check_env(kinematic, skip_render_check=True)  # no exemption


def test_render_rgb_array():
    env = parallel_env(sc_small(), render_mode="rgb_array", render_size=(320, 200))
    env.reset(seed=1)
    frame = env.render()
    assert frame.shape == (200, 320, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # arena, target, robots drawn
    for env in (parallel_env(sc_small()), SwarmEnv(sc_small())):
        with pytest.warns(UserWarning, match="render method without specifying any render "
                                             "mode"):  # as Gymnasium's own envs warn
            assert env.render() is None


# --- spaces, observations, state ----------------------------------------------------------

def test_spaces_are_the_same_object():
    env = parallel_env(sc_small())
    assert env.observation_space("robot_0") is env.observation_space("robot_0")
    assert env.observation_space("robot_0") is env.observation_space("robot_2")
    assert env.action_space("robot_1") is env.action_space("robot_1")
    assert env.observation_space("robot_0").shape == (12 + 6,)
    assert env.possible_agents == ["robot_0", "robot_1", "robot_2"]


def test_observation_contents_by_hand():
    # robot at (1, 1), r = 0.1; a disc of radius 0.1 at (1.4, 1): ray 0 (+x) hits the
    # disc 0.4 − 0.1 − 0.1 = 0.2 m from the robot's surface; range 0.5 → 0.4.
    sc = one_robot(obstacles=[{"type": "circle", "center": [1.4, 1.0], "radius": 0.1}])
    env = parallel_env(sc)
    obs, _ = env.reset(seed=0)
    o = obs["robot_0"]
    assert o.dtype == np.float32 and o.shape == (18,)
    assert o[0] == pytest.approx(0.4, abs=1e-6)
    assert np.all(o[1:12] <= 1.0) and np.isfinite(o).all()
    assert o[6] == 1.0  # ray 6 (−x): the wall at x = 0 is 0.9 m away, beyond range
    np.testing.assert_allclose(o[12:14], [2.5 - 1.0, 0.0])  # target − position
    np.testing.assert_allclose(o[14:16], [0.0, 0.0])  # the virtual leader is the robot
    np.testing.assert_allclose(o[16:18], [0.0, 0.0])  # at rest


def test_observation_terms_configurable_by_constructor_and_scenario():
    sc = one_robot()
    env = parallel_env(sc, observation=["target", "velocity"])
    assert env.observation_space("robot_0").shape == (4,)
    obs, _ = env.reset()
    np.testing.assert_allclose(obs["robot_0"], [1.5, 0.0, 0.0, 0.0])
    sc2 = one_robot(learning={"observation": ["target"]})
    assert parallel_env(sc2).observation_space("robot_0").shape == (2,)
    with pytest.raises(ValueError, match="observation terms.*'nope'"):
        parallel_env(sc, observation=["nope"])


def test_state_is_a_global_array():
    env = parallel_env(sc_small())
    env.reset(seed=4)
    s = env.state()
    assert s.shape == (5 * 3 + 4,) and s.dtype == np.float32
    np.testing.assert_allclose(s[:6], env.sim.positions.ravel().astype(np.float32))
    np.testing.assert_allclose(s[-2:], [2.5, 1.0])


# --- determinism and the built-in controller ----------------------------------------------

def _rollout(env, seed, steps=150):
    rng = np.random.default_rng(7)
    obs, _ = env.reset(seed=seed)
    out = [np.stack([obs[a] for a in env.agents])]
    rewards = []
    for _ in range(steps):
        if not env.agents:
            break
        acts = {a: rng.uniform(-1, 1, 2) for a in env.agents}
        obs, rew, *_ = env.step(acts)
        out.append(np.stack(list(obs.values())))
        rewards.append(np.array(list(rew.values())))
    return out, rewards


def test_same_seed_same_bits_and_other_seed_differs():
    sc = sc_small(robots={**small()["robots"], "lidar": {"noise": 0.01, "dropout": 0.1}})
    a_obs, a_rew = _rollout(parallel_env(sc), seed=11)
    env = parallel_env(sc)
    _rollout(env, seed=5)  # an earlier episode must not leak into the next one
    b_obs, b_rew = _rollout(env, seed=11)
    assert len(a_obs) == len(b_obs)
    for x, y in zip(a_obs + a_rew, b_obs + b_rew):
        assert x.tobytes() == y.tobytes()
    c_obs, _ = _rollout(parallel_env(sc), seed=12)
    assert a_obs[0].tobytes() != c_obs[0].tobytes()


def _builtin_actions(env, ctl, max_speed):
    c = ctl.command(env.sim.sensed) / max_speed
    return {f"robot_{i}": c[k] for k, i in enumerate(np.flatnonzero(env.sim.active))}


@pytest.mark.slow  # 0.3 s or more in a warm quick run (testing.md)
@pytest.mark.parametrize("residual", [False, True])
def test_builtin_commands_reproduce_the_run_report(residual):
    # actions are commands / top speed: × top speed gives them back bit for bit only for
    # a power of two, not for square9's fitted 0.445 m/s
    sc = load_scenario("square9", ["robots.max_speed=0.5"])
    ref = deterministic_part(build_report(Simulation(sc).run()))
    env = parallel_env(sc, residual=residual)
    ctl = Controller(sc)
    env.reset(seed=sc.seed)
    while env.agents:
        if residual:
            acts = {a: np.zeros(2) for a in env.agents}
        else:
            acts = _builtin_actions(env, ctl, sc.robots.max_speed)
        _, _, _, _, infos = env.step(acts)
    reports = [info["report"] for info in infos.values()]
    assert reports and all(r == ref for r in reports)
    assert ref["robots"]["arrived"] > 0 and ref["steps"] > 100


def test_swarm_env_builtin_commands_reproduce_the_run_report():
    sc = sc_small(max_steps=300)
    ref = deterministic_part(build_report(Simulation(sc).run()))
    env = SwarmEnv(sc)
    ctl = Controller(sc)
    env.reset(seed=sc.seed)
    done = False
    while not done:
        a = np.zeros((3, 2))
        a[env.sim.active] = ctl.command(env.sim.sensed) / sc.robots.max_speed
        _, _, term, trunc, info = env.step(a)
        done = term or trunc
    assert info["report"] == ref


# --- rewards, terminations and truncations ------------------------------------------------

def test_arrival_terminates_with_progress_and_bonus():
    sc = one_robot(2.0, 1.0)  # 0.5 m from the target centre, 0.2 m from its edge
    env = parallel_env(sc)
    env.reset()
    total = 0.0
    steps = 0
    while env.agents:
        obs, rew, term, trunc, info = env.step({"robot_0": np.array([1.0, 0.0])})
        total += rew["robot_0"]
        steps += 1
    assert term == {"robot_0": True} and trunc == {"robot_0": False}
    assert info["robot_0"]["status"] == "arrived" and info["robot_0"]["events"] == []
    assert info["robot_0"]["report"]["end_reason"] == "all_done"
    # progress sums to the 0.2 m to the edge; +10 on arrival; no collision
    assert total == pytest.approx(0.2 + 10.0, abs=1e-9)
    assert steps == env.sim.arrival_step[0]


def test_crash_terminates_and_collision_episode_is_penalised():
    sc = scenario_from_data(small(
        robots={"count": 2, "formation": {"type": "explicit",
                                          "positions": [[1.0, 1.0], [1.5, 1.0]]}},
        collisions={"crash_speed": 0.3}))
    env = parallel_env(sc, reward={"collisions": {"robot_robot": 2.5}})
    env.reset()
    acts = {"robot_0": np.array([1.0, 0.0]), "robot_1": np.array([-1.0, 0.0])}
    for _ in range(20):
        obs, rew, term, trunc, info = env.step(acts)
        if info["robot_0"]["events"]:
            break
    assert term == {"robot_0": True, "robot_1": True}
    assert trunc == {"robot_0": False, "robot_1": False}
    assert info["robot_0"]["status"] == info["robot_1"]["status"] == "crashed"
    assert rew == {"robot_0": -2.5, "robot_1": -2.5}  # one robot–robot episode each
    ev = info["robot_0"]["events"]
    assert len(ev) == 1 and ev[0]["category"] == "robot_robot" and ev[0]["crash"]
    assert info["robot_1"]["events"] == ev
    assert env.agents == [] and env.sim.end_reason == "all_done"
    assert not np.any(obs["robot_0"])  # crashed: zero observation


def test_stall_truncates_everyone():
    env = parallel_env(sc_small(stall={"steps": 5, "distance": 0.01}))
    env.reset()
    for _ in range(5):
        obs, rew, term, trunc, info = env.step({a: np.zeros(2) for a in env.agents})
    assert env.sim.end_reason == "stall" and env.sim.steps == 5
    assert all(trunc.values()) and not any(term.values()) and env.agents == []
    assert all(info[a]["report"]["end_reason"] == "stall" for a in info)
    assert all(np.isfinite(o).all() and o.any() for o in obs.values())  # final obs


def test_max_steps_truncates_and_overrides_the_scenario():
    env = parallel_env(sc_small(), max_steps=3)
    env.reset()
    for _ in range(3):
        _, _, term, trunc, _ = env.step({a: np.array([0.0, 1.0]) for a in env.agents})
    assert env.sim.end_reason == "max_steps" and all(trunc.values()) and not any(term.values())
    with pytest.raises(ValueError, match="max_steps"):
        parallel_env(sc_small(), max_steps=0)


def test_failed_robot_terminates_and_keep_finished_keeps_it():
    sc = sc_small(faults=[{"step": 2, "robot": 1, "kind": "fail"}])
    env = parallel_env(sc)
    env.reset()
    acts = lambda: {a: np.array([0.3, 0.0]) for a in env.agents}  # noqa: E731
    env.step(acts())
    _, _, term, _, info = env.step(acts())  # the fault fires at the start of step 3
    assert term["robot_1"] and info["robot_1"]["status"] == "failed"
    assert env.agents == ["robot_0", "robot_2"]
    kept = parallel_env(sc, keep_finished=True)
    kept.reset()
    for _ in range(3):
        obs, rew, term, trunc, info = kept.step({a: np.array([0.3, 0.0]) for a in kept.agents})
    assert kept.agents == ["robot_0", "robot_1", "robot_2"]
    assert not any(term.values()) and info["robot_1"]["status"] == "failed"
    assert not obs["robot_1"].any() and rew["robot_1"] == 0.0


# --- rewards: selectable and pluggable ----------------------------------------------------

def test_reward_selectable_in_yaml_and_pluggable():
    sc = one_robot(2.0, 1.0, learning={"reward": {"progress": {"weight": 3.0}}})
    env = parallel_env(sc)
    env.reset()
    x0 = env.sim.positions[0, 0]
    _, rew, *_ = env.step({"robot_0": np.array([1.0, 0.0])})
    moved = env.sim.positions[0, 0] - x0
    assert moved > 0 and rew["robot_0"] == pytest.approx(3.0 * moved, rel=1e-9)

    @register_reward("test_speed_penalty")
    def speed_penalty(outcome, p):
        return -np.ones(len(outcome.robots))

    env = parallel_env(one_robot(), reward={"test_speed_penalty": {"weight": 0.5}})
    env.reset()
    _, rew, *_ = env.step({"robot_0": np.zeros(2)})
    assert rew == {"robot_0": -0.5}
    with pytest.raises(ValueError, match=r"learning\.reward\.nope: unknown reward term"):
        parallel_env(one_robot(learning={"reward": {"nope": {}}}))
    with pytest.raises(ValueError, match=r"reward\.arrival\.bonus"):
        parallel_env(one_robot(), reward={"arrival": {"bonus": "x"}})



@pytest.mark.parametrize("terms", [None, {"arrival": {"bonus": 2.9, "weight": 0.41},
                                          "collisions": {"robot_wall": 0.3, "weight": 1.3},
                                          "progress": {"weight": -0.37}}])
def test_compiled_reward_equals_the_terms_summed_in_numpy(terms):
    # The env sums built-in terms in one compiled pass when a step has no collision;
    # a callable reward takes the general path (StepOutcome, numpy). Same bits.
    from swarmphys.envs import Reward

    general = Reward(terms)
    fast = parallel_env(sc_small(), reward=terms)
    slow = parallel_env(sc_small(), reward=lambda o: general(o))
    assert fast.core.fast_reward is not None and slow.core.fast_reward is None
    f_obs, f_rew = _rollout(fast, seed=3, steps=300)
    s_obs, s_rew = _rollout(slow, seed=3, steps=300)
    assert len(f_rew) == len(s_rew) > 50
    for x, y in zip(f_obs + f_rew, s_obs + s_rew):
        assert x.tobytes() == y.tobytes()
    assert fast.sim.collisions.events  # the run had collisions (the general path too)
    assert sum(len(r) for r in f_rew) > 0 and any(r.any() for r in f_rew)


def test_actions_scale_to_max_speed_and_clip_to_it():
    env = parallel_env(sc_small())
    env.reset(seed=1)
    v = env.scenario.robots.max_speed
    env.step({"robot_0": np.array([0.5, -0.25]), "robot_1": np.array([1.0, 1.0]),
              "robot_2": np.array([3.0, 0.0])})
    cmd = env.sim.command
    assert cmd[0].tolist() == [0.5 * v, -0.25 * v]  # well inside: passed unchanged
    assert np.hypot(*cmd[1]) == pytest.approx(v, rel=1e-12)  # diagonal: clipped to v
    np.testing.assert_allclose(cmd[1], [v / math.sqrt(2)] * 2, rtol=1e-12)
    assert cmd[2].tolist() == [v, 0.0]  # component clipped to 1, then exactly v


@pytest.mark.parametrize("residual", [False, True])
def test_the_simulation_skips_its_check_only_for_the_envs_own_checked_actions(residual):
    """The env checked, clipped and scaled the actions: the Simulation takes that very
    array unchecked; a clipped or residual command is a new array, and checked."""
    env = parallel_env(sc_small(), residual=residual)
    env.reset(seed=1)
    policy = env.core.policy
    env.step({a: np.array([0.5, -0.25]) for a in env.agents})   # inside the limit
    if residual:
        assert policy.finite_command is None and env.sim.last_scan.command is not policy.action
    else:
        assert policy.finite_command is policy.action is env.sim.last_scan.command
    env.step({a: np.array([1.0, 1.0]) for a in env.agents})     # over it: clipped
    assert policy.finite_command is None and env.sim.last_scan.command is not policy.action


def test_swarm_env_observations_are_not_overwritten_by_later_steps():
    env = SwarmEnv(sc_small())
    first, _ = env.reset(seed=2)
    kept = first.copy()
    obs, *_ = env.step(np.full((3, 2), 0.5))
    env.step(np.full((3, 2), 0.5))
    assert first.tobytes() == kept.tobytes() and not np.array_equal(obs, first)

# --- bad actions ----------------------------------------------------------------------------

def test_bad_actions_are_clear_value_errors():
    env = parallel_env(sc_small(faults=[{"step": 1, "robot": 2, "kind": "fail"}]))
    env.reset()
    good = {a: np.zeros(2) for a in env.agents}
    with pytest.raises(ValueError, match=r"robot_0.*expected an array of shape \(2,\)"
                                         r".*found shape \(3,\)"):
        env.step({**good, "robot_0": np.zeros(3)})
    with pytest.raises(ValueError, match="robot_1: action .*nan.* is not finite"):
        env.step({**good, "robot_1": np.array([math.nan, 0.0])})
    with pytest.raises(ValueError, match="'robot_7' is not an agent"):
        env.step({**good, "robot_7": np.zeros(2)})
    with pytest.raises(ValueError, match="no action for alive agent.*robot_1"):
        env.step({"robot_0": np.zeros(2)})
    env.step(good)  # the bad calls changed nothing
    env.step({a: np.zeros(2) for a in env.agents})  # robot_2 fails at the start of step 2
    assert "robot_2" not in env.agents
    with pytest.raises(ValueError, match="'robot_2' is not alive"):
        env.step({a: np.zeros(2) for a in ("robot_0", "robot_1", "robot_2")})
    genv = SwarmEnv(sc_small())
    genv.reset()
    with pytest.raises(ValueError, match=r"shape \(3, 2\)"):
        genv.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="not finite"):
        genv.step(np.full((3, 2), np.nan))


def test_compiled_observation_equals_the_term_functions():
    from swarmphys.envs.observations import OBSERVATION_TERMS, ObservationLayout

    sc = sc_small(robots={**small()["robots"], "lidar": {"noise": 0.02}})
    env = parallel_env(sc, observation=["velocity", "lidar", "leader", "target"])
    env.reset(seed=2)
    for _ in range(30):
        env.step({a: np.array([0.8, -0.3]) for a in env.agents})
    sensed = env.sim.sensed
    layout = ObservationLayout(["velocity", "lidar", "leader", "target"], sc)
    assert layout.compiled
    by_terms = np.concatenate([OBSERVATION_TERMS[n].fn(sensed, sc).astype(np.float32)
                               for n in layout.names], axis=1)
    assert layout.build(sensed).tobytes() == by_terms.tobytes()
    assert env.core.obs.tobytes() == by_terms.tobytes()  # the step's own (kernels.settle)


@pytest.mark.slow
def test_bench_section_env_overhead_runs_and_follows_the_simulation():
    from swarmphys.tools import bench

    rows = bench.env_overhead(quick=True)
    assert [r["env"] for r in rows] == ["parallel", "gym"]
    for r in rows:
        assert r["steps"] > 0 and r["ratio"] > 0 and r["agent_steps_per_second"] > 0
    text = "\n".join(bench.format_envs(rows, bench.TARGETS))
    assert "7. learning environments" in text and "agent-steps/s" in text


def test_swarm_env_info_has_each_robots_reward():
    sc = sc_small(faults=[{"step": 3, "robot": 1, "kind": "fail"}])
    env = SwarmEnv(sc)
    env.reset(seed=1)
    par = parallel_env(sc)
    par.reset(seed=1)
    for _ in range(6):
        acting = np.flatnonzero(env.sim.active)
        a = np.tile([0.6, 0.2], (3, 1))
        _, total, _, _, info = env.step(a)
        _, rew, *_ = par.step({f"robot_{i}": a[i] for i in acting})
        expect = np.zeros(3)
        for name, r in rew.items():
            expect[int(name[6:])] = r
        assert info["rewards"].tolist() == expect.tolist()
        assert total == pytest.approx(info["rewards"].sum(), abs=1e-12)
    assert not info["alive"][1] and info["rewards"][1] == 0.0  # failed at step 3


@pytest.mark.parametrize("value", [True, "1"])
def test_reward_numbers_are_strict(value):
    from swarmphys.envs.rewards import Reward

    with pytest.raises(ValueError, match="reward.progress.weight: Input should be a valid number"):
        Reward({"progress": {"weight": value}})
    assert Reward({"progress": {"weight": 2}}) is not None     # an int is a number
