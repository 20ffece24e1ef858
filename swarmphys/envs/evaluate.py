"""Episodes of a policy over seeds, run by the sweep's executors (in this process, in
worker processes or on a Dask cluster), so a population is evaluated like a sweep."""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from swarmphys import Observations, Scenario, SimulationError
from swarmphys.core.swarm.controller import Controller
from swarmphys.experiments.sweep import Plan, Run, failure_message
from swarmphys.experiments.sweep.executors import results_of
from swarmphys.output.report import flat_metrics

from ._core import SwarmCore, resolve_scenario

Policy = Callable[[np.ndarray, Observations], np.ndarray]
"""``policy(obs, sensed) -> actions``: obs (M, K) float32, the alive robots' env
observations; sensed, what the behaviors would see (for policies built on them);
actions (M, 2) in [-1, 1]."""


@dataclass(frozen=True)
class BehaviorPolicy:
    """The behavior-based controller (eq. 1/4) with the given behaviors' parameters
    (``{name: {weight: …, …}}``, the scenario's ``behaviors`` key), as a policy: a
    point in a search over the paper's weights. Picklable, for worker processes."""

    behaviors: Mapping[str, Mapping[str, Any]]
    max_speed: float = 1.0
    _controller: Any = field(default=None, compare=False, repr=False)

    def __call__(self, obs: np.ndarray, sensed: Observations) -> np.ndarray:
        ctl = self._controller
        if ctl is None:
            from swarmphys import scenario_from_data

            sc = scenario_from_data({"behaviors": {k: dict(v) for k, v in
                                                   self.behaviors.items()},
                                     "robots": {"max_speed": self.max_speed}})
            ctl = Controller(sc)
            object.__setattr__(self, "_controller", ctl)
        return ctl.command(sensed) / self.max_speed

    def __getstate__(self):
        return {"behaviors": {k: dict(v) for k, v in self.behaviors.items()},
                "max_speed": self.max_speed}

    def __setstate__(self, state):
        object.__setattr__(self, "behaviors", state["behaviors"])
        object.__setattr__(self, "max_speed", state["max_speed"])
        object.__setattr__(self, "_controller", None)


def episode(policy: Policy, scenario, seed: int, **env_kwargs) -> dict[str, Any]:
    """One episode of ``policy`` from ``seed``: the report's flat metrics, ``seed``,
    ``return`` (the rewards summed over robots and steps) and ``agent_steps``."""
    core = SwarmCore(scenario, **env_kwargs)
    core.reset(seed)
    total, agent_steps = 0.0, 0
    while len(core.alive):
        actions = policy(core.obs, core.sim.sensed)
        agent_steps += len(core.alive)
        rewards, _ = core.step(actions, want_events=False)
        total += float(rewards.sum())
    row = {"seed": int(seed), **flat_metrics(core.report()), "return": total,
           "agent_steps": agent_steps}
    return row


def _work(policies: tuple[Policy, ...], which: tuple[int, ...], env_kwargs: dict,
          run_id: int, data: dict, overrides, seed: int, imports: tuple[str, ...] = ()
          ) -> tuple[int, dict | None, str | None]:
    """One episode (of policy ``policies[which[run_id]]``) as a sweep's work function
    (module level: picklable with partial)."""
    try:
        for module in imports:
            importlib.import_module(module)
        from swarmphys import scenario_from_data

        sc = scenario_from_data(data, seed=seed)
        return run_id, episode(policies[which[run_id]], sc, seed, **env_kwargs), None
    except Exception as e:  # noqa: BLE001 - the failure becomes the episode's error
        return run_id, None, failure_message(e)


def check_seeds(seeds) -> list[int]:
    """``seeds`` as a list of ints, or ValueError: a non-empty sequence of whole numbers
    ≥ 0 (``range(10)``, a list, an integer array); a string is not one (``"12"`` would
    be the seeds 1 and 2), nor is a bare number (``range(n)`` gives n seeds)."""
    if isinstance(seeds, (str, bytes)) or not isinstance(seeds, (Sequence, np.ndarray)):
        raise ValueError(f"seeds: expected a list of whole numbers ≥ 0 (e.g. range(10)), "
                         f"found {type(seeds).__name__} {seeds!r}")
    out = []
    for s in seeds:
        if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0:
            raise ValueError(f"seeds: expected whole numbers ≥ 0, found {s!r}")
        out.append(int(s))
    if not out:
        raise ValueError("seeds: expected at least one seed, found none")
    return out


def evaluate(policy: Policy, scenario, seeds: Sequence[int], *, jobs: int = 1,
             scheduler=None, max_steps: int | None = None, **env_kwargs) -> pd.DataFrame:
    """Run ``policy`` once per seed of ``scenario`` (a Scenario, path or built-in name)
    and return one row per episode, in the order of ``seeds``: ``seed``, the report's
    fields as a sweep's results table has them (``arrived``, ``collision_episodes``,
    ``end_reason``, …), ``return`` and ``agent_steps``.

    jobs, scheduler: as ``swarmphys sweep`` (worker processes, a Dask cluster); the
        policy must then be picklable. env_kwargs: ``reward``, ``observation``,
        ``residual`` as for :func:`~swarmphys.envs.parallel_env`.
    Raises SimulationError naming the first seed whose episode failed.
    """
    df = evaluate_population([policy], scenario, seeds, jobs=jobs, scheduler=scheduler,
                             max_steps=max_steps, **env_kwargs)
    return df.drop(columns="policy")


def evaluate_population(policies: Sequence[Policy], scenario, seeds: Sequence[int], *,
                        jobs: int = 1, scheduler=None, max_steps: int | None = None,
                        **env_kwargs) -> pd.DataFrame:
    """:func:`evaluate` for several policies at once (a generation of an evolution
    strategy) as one sweep: the workers start once for all the episodes. One row per
    (policy, seed), policy by policy, each in the order of ``seeds``; column ``policy``
    is the policy's index in ``policies``."""
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"jobs: expected a whole number ≥ 1, found {jobs!r}")
    sc: Scenario = resolve_scenario(scenario, max_steps)
    seeds = check_seeds(seeds)
    policies = tuple(policies)
    if not policies:
        raise ValueError("policies: expected at least one policy, found none")
    which = tuple(p for p in range(len(policies)) for _ in seeds)
    runs = [Run(run_id=k, point=which[k], seed=s, overrides=())
            for k, s in enumerate(seeds * len(policies))]
    plan = Plan(scenario=sc.name, data=sc.to_data(), params={}, seeds=seeds,
                points=[{} for _ in policies], scenarios=[sc], runs=runs, columns=[])
    work = functools.partial(_work, policies, which, env_kwargs)
    rows: dict[int, dict] = {}
    errors = []
    for run, metrics, error in results_of(runs, plan, jobs=jobs, scheduler=scheduler,
                                          work=work):
        if error is None:
            rows[run.run_id] = {"policy": which[run.run_id], **metrics}
        else:
            errors.append((run.run_id, run.seed, error))
    if errors:
        _, seed, error = min(errors)
        raise SimulationError(f"evaluate: {len(errors)} of {len(runs)} episodes failed; "
                              f"seed {seed}: {error}")
    return pd.DataFrame([rows[k] for k in range(len(runs))])
