"""Train one small policy shared by every robot with Stable-Baselines3's PPO, over
``SwarmEnv`` on the paper's square9, and score it on fresh seeds against standing
still, random actions and the paper's controller (docs/guide/learning.md).

    pip install 'swarmphys[rl,ppo]'        # torch (CPU) and stable-baselines3
    python examples/ppo_shared_policy.py --minutes 12

Each robot is one of SB3's environments (:class:`RobotsVecEnv`): the network sees one
robot's observation (its lidar, target − position, leader − position, velocity) and
gives that robot's action, so the nine robots share its weights and each step yields
nine samples. The reward is the environment's default, per robot: progress to the
target (1 per metre), −1 per collision episode, +10 on arrival. A robot that finishes
(arrives or crashes) is done for SB3; until the swarm's episode ends it is a "dead"
environment with zero observations and rewards, and then every robot starts the next
episode (the usual treatment of agents that leave a parallel game early).
Not run in CI: it needs torch.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from swarmphys.envs import BehaviorPolicy, SwarmEnv, evaluate

SCENARIO = "paper/square9"


class RobotsVecEnv(VecEnv):
    """A SwarmEnv's N robots as N environments of one SB3 ``VecEnv`` (parameter sharing).

    ``step`` rewards are the robots' own (``info["rewards"]``); a robot is done in the
    step it finishes (terminated) and, with every other robot, when the episode ends
    (terminated or truncated: ``TimeLimit.truncated`` and ``terminal_observation`` for
    the value bootstrap); the swarm then resets with the next seed."""

    def __init__(self, env: SwarmEnv, seed: int = 0) -> None:
        self.env = env
        box = env.observation_space
        row = spaces.Box(box.low[0], box.high[0], dtype=np.float32)
        super().__init__(env.core.n, row, spaces.Box(-1.0, 1.0, (2,), dtype=np.float32))
        self._seed = seed
        self._alive = np.zeros(env.core.n, bool)
        self._actions = None

    def reset(self):
        obs, info = self.env.reset(seed=self._seed)
        self._seed += 1
        self._alive = info["alive"]
        return obs

    def step_async(self, actions) -> None:
        self._actions = np.asarray(actions, dtype=float)

    def step_wait(self):
        obs, _, terminated, truncated, info = self.env.step(self._actions)
        rewards = info["rewards"].astype(np.float32)
        was, now = self._alive, info["alive"]
        ended = terminated or truncated
        dones = was & ~now if not ended else np.ones(self.num_envs, bool)
        infos = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i]
            infos[i]["TimeLimit.truncated"] = bool(truncated and was[i])
        if ended:
            obs = self.reset()
        else:
            self._alive = now
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        return [getattr(self.env, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name, *args, indices=None, **kwargs):
        return [getattr(self.env, method_name)(*args, **kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None):
        return [False] * len(self._indices(indices))

    def _indices(self, indices):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else indices


class ModelPolicy:
    """A trained SB3 model as an ``evaluate`` policy: each robot's row, deterministic."""

    def __init__(self, model) -> None:
        self.model = model

    def __call__(self, obs, sensed):
        return self.model.predict(obs, deterministic=True)[0]


class RandomPolicy:
    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, obs, sensed):
        return self.rng.uniform(-1.0, 1.0, (len(obs), 2))


def summary(df) -> dict:
    s = df["arrived"] - df["collision_episodes"] - df["active"]
    return {"arrived": float(df["arrived"].mean()),
            "collision_episodes": float(df["collision_episodes"].mean()),
            "left_behind": float(df["active"].mean()), "score": float(s.mean()),
            "score_sd": float(s.std(ddof=1)), "return": float(df["return"].mean()),
            "steps": float(df["steps"].mean())}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=12.0, help="wall-time budget of training")
    ap.add_argument("--timesteps", type=int, default=None,
                    help="train this many agent-steps instead (a machine-independent length)")
    ap.add_argument("--max-steps", type=int, default=1000,
                    help="truncate training episodes here (steps of 0.1 s); test episodes "
                         "run to the scenario's own end (max_steps 8000, stall)")
    ap.add_argument("--load", default=None, help="score this saved model (.zip), no training")
    ap.add_argument("--test-seeds", type=int, default=20)
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    ap.add_argument("--save", default=None, help="save the model here (.zip)")
    ap.add_argument("--json", default=None, help="write the numbers here")
    args = ap.parse_args(argv)

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(args.threads)

    class Budget(BaseCallback):
        """Stop training when the wall-time budget is spent."""

        def __init__(self, seconds: float) -> None:
            super().__init__()
            self.end = time.perf_counter() + seconds

        def _on_step(self) -> bool:
            return time.perf_counter() < self.end

    env = RobotsVecEnv(SwarmEnv(SCENARIO, max_steps=args.max_steps), seed=0)
    t0 = time.perf_counter()
    if args.load:
        model = PPO.load(args.load, env=env, device="cpu")
    else:
        model = PPO("MlpPolicy", env, n_steps=256, batch_size=256, n_epochs=5, gamma=0.99,
                    learning_rate=3e-4, ent_coef=0.0, policy_kwargs={"net_arch": [64, 64]},
                    seed=0, device="cpu", verbose=0)
        if args.timesteps:
            model.learn(total_timesteps=args.timesteps)
        else:
            model.learn(total_timesteps=10**9, callback=Budget(60 * args.minutes))
    train_s = time.perf_counter() - t0
    if args.save:
        model.save(args.save)

    test = list(range(1000, 1000 + args.test_seeds))
    env0 = SwarmEnv(SCENARIO)
    sc = env0.core.scenario
    policies = {"PPO (deterministic)": ModelPolicy(model),
                "paper's controller (w1 1, w2 0.2)": BehaviorPolicy(sc.behaviors,
                                                                    sc.robots.max_speed),
                "random actions": RandomPolicy(0),
                "standing still": BehaviorPolicy({"move_to_goal": {"weight": 0.0}},
                                                 sc.robots.max_speed)}
    results = {"scenario": SCENARIO, "train_max_steps": args.max_steps,
               "loaded": args.load, "train_seconds": train_s,
               "agent_steps": int(model.num_timesteps), "test_seeds": test, "policies": {}}
    for name, pol in policies.items():
        df = evaluate(pol, SCENARIO, test)
        results["policies"][name] = summary(df)
        r = results["policies"][name]
        print(f"{name:36s} arrived {r['arrived']:.2f}  collisions {r['collision_episodes']:.2f}"
              f"  left behind {r['left_behind']:.2f}  score {r['score']:+.2f} ± "
              f"{r['score_sd']:.2f} (sd)  return {r['return']:.1f}", flush=True)
    if not args.load:
        print(f"trained {model.num_timesteps:,} agent-steps in {train_s / 60:.1f} min")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    return results


if __name__ == "__main__":
    main()
