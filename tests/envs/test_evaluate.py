"""envs.evaluate: episodes of a policy run by the sweep's executors."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
from test_envs import small  # noqa: E402

from swarmphys import Simulation, SimulationError, scenario_from_data  # noqa: E402
from swarmphys.envs import BehaviorPolicy, evaluate, parallel_env  # noqa: E402
from swarmphys.output.report import build_report, flat_metrics  # noqa: E402


def _scenario():
    return scenario_from_data(small(max_steps=300))


def _env_return(sc, seed, policy):
    env = parallel_env(sc)
    env.reset(seed=seed)
    total = 0.0
    while env.agents:
        alive = np.flatnonzero(env.sim.active)
        acts = policy(None, env.sim.sensed)
        _, rew, *_ = env.step({f"robot_{i}": acts[k] for k, i in enumerate(alive)})
        total += sum(rew.values())
    return total


def test_evaluate_rows_are_the_runs_reports_and_returns():
    sc = _scenario()
    policy = BehaviorPolicy(sc.behaviors, sc.robots.max_speed)
    df = evaluate(policy, sc, [5, 3])
    assert list(df["seed"]) == [5, 3]
    for seed, row in zip([5, 3], df.to_dict("records")):
        sim = Simulation(scenario_from_data(sc.to_data(), seed=seed)).run()
        ref = flat_metrics(build_report(sim))
        for k, v in ref.items():
            if k != "wall_time_s":
                assert row[k] == v or (v is None and row[k] != row[k]), k
        assert row["return"] == _env_return(sc, seed, policy)
    assert df.loc[0, "arrived"] != df.loc[1, "arrived"] or \
        df.loc[0, "steps"] != df.loc[1, "steps"]  # two seeds, two formations


@pytest.mark.slow
def test_evaluate_in_worker_processes_matches_serial():
    sc = _scenario()
    policy = BehaviorPolicy({"avoid_collision": {"weight": 0.5, "gain": 0.02},
                             "move_to_goal": {"weight": 0.4}}, sc.robots.max_speed)
    serial = evaluate(policy, sc, [1, 2, 3])
    pooled = evaluate(policy, sc, [1, 2, 3], jobs=2)
    cols = [c for c in serial.columns if c != "wall_time_s"]
    assert serial[cols].equals(pooled[cols])


def nan_policy(obs, sensed):
    return np.full((len(obs), 2), np.nan)


def test_evaluate_failure_names_the_seed():
    with pytest.raises(SimulationError, match=r"2 of 2 episodes failed; seed 4: "
                                              r"ValueError: robot_\d: action .* not finite"):
        evaluate(nan_policy, _scenario(), [4, 6])


@pytest.mark.slow
def test_evaluate_population_is_evaluate_per_policy_in_one_pool():
    from swarmphys.envs import evaluate_population

    sc = _scenario()
    slow = BehaviorPolicy({"avoid_collision": {"weight": 0.5, "gain": 0.02},
                           "move_to_goal": {"weight": 0.2}}, sc.robots.max_speed)
    fast = BehaviorPolicy({"avoid_collision": {"weight": 0.5, "gain": 0.02},
                           "move_to_goal": {"weight": 0.9}}, sc.robots.max_speed)
    df = evaluate_population([slow, fast], sc, [1, 2], jobs=2)
    assert df["policy"].tolist() == [0, 0, 1, 1] and df["seed"].tolist() == [1, 2, 1, 2]
    cols = [c for c in df.columns if c not in ("wall_time_s", "policy")]
    for k, p in enumerate((slow, fast)):
        one = evaluate(p, sc, [1, 2])
        assert df[df["policy"] == k][cols].reset_index(drop=True).equals(one[cols])
    assert df.loc[0, "return"] != df.loc[2, "return"]  # the two policies differ
