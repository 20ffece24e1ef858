"""Learning interface (extra ``rl``): the swarm as a PettingZoo ``ParallelEnv``
(:func:`parallel_env`), as one Gymnasium env (:class:`SwarmEnv`), and
:func:`evaluate` for a population of controllers; importing it registers the Gymnasium
ids ``swarmphys/<scenario>-v0``. docs/guide/learning.md."""

from ._core import UnusedOptionsWarning
from .evaluate import BehaviorPolicy, episode, evaluate, evaluate_population
from .gym import SwarmEnv
from .observations import OBSERVATION_TERMS, ObservationLayout, register_observation
from .parallel import SwarmParallelEnv, parallel_env
from .registration import env_id, register_builtins
from .rewards import REWARDS, Reward, RewardParams, StepOutcome, register_reward
from .vector import SwarmVectorEnv

register_builtins()

__all__ = ["OBSERVATION_TERMS", "REWARDS", "BehaviorPolicy", "ObservationLayout", "Reward",
           "RewardParams", "StepOutcome", "SwarmEnv", "SwarmParallelEnv", "SwarmVectorEnv",
           "UnusedOptionsWarning",
           "env_id", "episode", "evaluate", "evaluate_population", "parallel_env",
           "register_builtins", "register_observation", "register_reward"]
