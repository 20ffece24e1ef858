"""B worlds of one scenario as a Gymnasium vector environment (docs/guide/learning.md,
"Vector environments").

By default the B `SwarmEnv` worlds are stepped in turn, in
this process, for kinematic and rigid contacts alike: it is Gymnasium's own
``SyncVectorEnv`` (so autoreset, infos and seeding are exactly Gymnasium's), with the
environments' one action check on the whole batch. With ``workers=k`` the worlds are
split into k contiguous chunks, each stepped in turn by a worker process (spawned,
as the sweep's are) with the same per-world autoreset rule, and the results are
batched here in world order: the same numbers and infos as in-process.

Kinematic worlds inside the compiled run's model (:func:`swarmphys.core.paths.whole_run.refusal`)
with built-in observation and reward terms, ``action="velocity"``, no residual, no
``render_mode``, in process and with next-step autoreset, step through the compiled step
of B worlds instead (:class:`_Compiled`, :mod:`swarmphys.core.paths.compiled_step`): one call
steps every world, one more builds every observation and reward with the environments'
own kernels (``envs._kernels.settle``), and only a world whose episode ends goes
through Python (its report). The numbers are those of the B SwarmEnvs; the report's
``step_path`` says ``compiled``.
"""

from __future__ import annotations

import functools
import multiprocessing as mp
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from ._core import (
    RewardLike,
    ScenarioLike,
    episode_seed,
    real_actions,
    refuse_options,
    resolve_scenario,
)
from ._kernels import vector_actions, vector_settle
from .gym import SwarmEnv


class SwarmVectorEnv(SyncVectorEnv):
    """``num_envs`` independent worlds of ``scenario`` as one
    ``gymnasium.vector.VectorEnv``: observations (B, N, K), actions (B, N, 2), rewards,
    terminations and truncations (B,), infos batched as Gymnasium batches them (each
    key with its ``_key`` mask).

    **Autoreset** as Gymnasium defines it (``autoreset_mode``, default next-step: the
    step after a world's episode ended resets it, ignoring its action, with reward 0;
    same-step: the ending step resets at once, the ended episode's last observation
    and info in ``info["final_obs"]``, ``info["final_info"]``; disabled: reset worlds
    with ``reset(options={"reset_mask": mask})``). An autoreset continues the world's
    ``np_random`` stream (``SwarmEnv.reset``).

    **Seeds**: ``reset(seed=s)`` gives world i the seed s + i (a list gives each its
    own); the first ``reset()`` without a seed uses the scenario's seed as s, so that
    the worlds differ and repeat run to run; later unseeded resets continue each
    world's stream.

    World i is, bit for bit, a ``SwarmEnv(scenario, ...)`` reset with world i's seed
    and stepped with row i of the actions.

    Args:
        scenario: a Scenario, a path or a built-in name.
        num_envs: B, the number of worlds (≥ 1).
        render_mode: as for [SwarmEnv][swarmphys.envs.SwarmEnv]; ``render()`` gives
            one frame per world.
        max_steps: overrides the scenario's ``max_steps``.
        reward: as for [parallel_env][swarmphys.envs.parallel_env].
        observation: observation term names; default ``learning.observation``.
        residual: add the action to the behaviors' sum; default ``learning.residual``.
        action: ``"velocity"`` or ``"drive"``, as for SwarmEnv.
        render_size: (W, H) of ``render()``, px.
        autoreset_mode: an ``AutoresetMode`` or its value (``"NextStep"``, …).
        workers: None or 1: the worlds are stepped in this process; k ≥ 2: in k worker
            processes (spawned: a script that makes one needs an
            ``if __name__ == "__main__":`` guard), each with a contiguous chunk of the
            worlds. No ``render_mode`` then (the frames stay in the workers).
        threads: numba threads the compiled step spreads the worlds over (kinematic
            worlds on the compiled step only; at most ``NUMBA_NUM_THREADS``). 1 by
            default: a parallel step waits for every thread, which on a busy machine
            costs more than the second core gives (docs/notes/performance.md).
    """

    def __init__(self, scenario: ScenarioLike, num_envs: int, render_mode: str | None = None,
                 max_steps: int | None = None, reward: RewardLike = None, *,
                 observation: Sequence[str] | None = None, residual: bool | None = None,
                 action: str = "velocity", render_size: tuple[int, int] = (640, 480),
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 workers: int | None = None, threads: int = 1) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs: expected a whole number ≥ 1, found {num_envs!r}")
        if workers is not None and (isinstance(workers, bool) or not isinstance(
                workers, (int, np.integer)) or not 1 <= workers <= num_envs):
            raise ValueError(f"workers: expected None or a whole number from 1 to num_envs "
                             f"({num_envs}), found {workers!r}")
        if workers is not None and workers > 1 and render_mode is not None:
            raise ValueError("workers: the worlds' frames stay in the worker processes; "
                             "render with workers=None")
        sc = resolve_scenario(scenario, max_steps)
        make = functools.partial(SwarmEnv, sc, render_mode, None, reward,
                                 observation=observation, residual=residual, action=action,
                                 render_size=render_size)
        super().__init__([_unrecorded(make)] * int(num_envs), autoreset_mode=autoreset_mode)
        self.scenario = sc
        self.render_mode = render_mode
        n = sc.robot_count
        self._action_shape = (self.num_envs, n, 2)
        self._seeded = False
        self._pool: _Pool | None = None
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) \
                or threads < 1:
            raise ValueError(f"threads: expected a whole number ≥ 1, found {threads!r}")
        self._compiled = _Compiled.of(self, int(threads)) \
            if (workers is None or workers == 1) and render_mode is None and \
            self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        if workers is not None and workers > 1:
            for env in self.envs:  # the worlds live in the workers
                env.close()
            self.envs = []
            self._pool = _Pool(_unrecorded(make), int(num_envs), int(workers),
                               self.autoreset_mode)

    @property
    def step_path(self) -> str:
        """How the worlds are stepped: ``"compiled"`` (the compiled step, all B in one
        call), ``"workers"`` (in worker processes) or ``"in-process"`` (one SwarmEnv
        after another, as Gymnasium's SyncVectorEnv)."""
        if self._compiled is not None:
            return "compiled"
        return "workers" if self._pool is not None else "in-process"

    @property
    def worker_chunks(self) -> list[tuple[int, int]]:
        """The worlds each worker process steps, as ``(first, end)`` ranges; empty
        without workers."""
        return list(self._pool.chunks) if self._pool is not None else []

    @property
    def worker_processes(self) -> list:
        """The worker processes (``multiprocessing`` processes), one per chunk; empty
        without workers."""
        return list(self._pool.procs) if self._pool is not None else []

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is None and not self._seeded:
            seed = self.scenario.seed
        if isinstance(seed, np.integer):
            seed = int(seed)
        if isinstance(seed, bool) or (
                seed is not None and not isinstance(seed, (int, list, tuple))):
            raise ValueError(f"{self.scenario.name}: seed: expected None, a whole number or a "
                             f"list of {self.num_envs}, found {seed!r}")
        if isinstance(seed, tuple):
            seed = list(seed)
        self._seeded = True
        if self._compiled is not None:
            return self._compiled.reset(seed, options)
        if self._pool is None:
            return super().reset(seed=seed, options=options)
        return self._pool_reset(seed, options)

    def step(self, actions):
        a = real_actions(actions, self._action_shape, f"{self.scenario.name}: actions")
        if self._compiled is not None:
            return self._compiled.step(a)
        if self._pool is None:
            return super().step(a)
        infos: dict[str, Any] = {}
        results = self._pool.call("step", [a[lo:hi] for lo, hi in self._pool.chunks])
        for i, (obs, reward, term, trunc, info, final) in enumerate(
                r for chunk in results for r in chunk):
            self._env_obs[i] = obs
            self._rewards[i], self._terminations[i], self._truncations[i] = reward, term, trunc
            if final is not None:
                infos = self._add_info(infos, final, i)
            infos = self._add_info(infos, info, i)
        self._observations = np.stack(self._env_obs)
        return (self._observations.copy(), self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), infos)

    def _pool_reset(self, seed, options):
        """``reset`` through the workers, as ``SyncVectorEnv.reset`` does in process."""
        seeds = [None] * self.num_envs if seed is None else \
            [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: a list of {self.num_envs} seeds, found {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None and not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                                     and mask.shape == (self.num_envs,) and mask.any()):
            raise ValueError(f"options['reset_mask']: expected a bool array of shape "
                             f"({self.num_envs},) with a True, found {mask!r}")
        if mask is None:
            mask = np.ones(self.num_envs, bool)
        self._terminations[mask] = False
        self._truncations[mask] = False
        work = [(seeds[lo:hi], options, mask[lo:hi]) for lo, hi in self._pool.chunks]
        infos: dict[str, Any] = {}
        results = self._pool.call("reset", work)
        for i, got in enumerate(r for chunk in results for r in chunk):
            if got is not None:
                self._env_obs[i], info = got
                infos = self._add_info(infos, info, i)
        self._observations = np.stack(self._env_obs)
        return self._observations.copy(), infos

    def close_extras(self, **kwargs) -> None:
        if self._pool is not None:
            self._pool.close()
        super().close_extras(**kwargs)


class _Compiled:
    """The B worlds of a :class:`SwarmVectorEnv` on the compiled step (module docstring).
    World b's episode seed and ``np_random`` are those of ``venv.envs[b]`` (its
    SwarmEnv, whose Simulation is filled from the world's state only to build its
    report when an episode ends)."""

    @classmethod
    def of(cls, venv: SwarmVectorEnv, threads: int) -> _Compiled | None:
        from swarmphys import Simulation
        from swarmphys.core.paths import whole_run

        core = venv.envs[0].core
        if core._settle_consts is None or core.residual or core._direct is not None \
                or core.layout.wants_heading:
            return None
        if whole_run.refusal(Simulation(venv.scenario)) is not None:
            return None
        return cls(venv, threads)

    def __init__(self, venv: SwarmVectorEnv, threads: int) -> None:
        from swarmphys.core.paths import stepped_worlds, whole_run
        from swarmphys.core.physics.world import static_space

        self.venv = venv
        self.sc = venv.scenario
        sim = venv.envs[0].core.sim
        self.worlds = stepped_worlds.Worlds(whole_run.Inputs(sim), venv.num_envs,
                                            threads=threads)
        b, n = venv.num_envs, self.sc.robot_count
        core = venv.envs[0].core
        self.core = core
        self.consts = core._settle_consts
        self.reward = core.fast_reward
        self.space = static_space(self.sc)
        self.commands = np.zeros((b, n, 2))
        self.before = np.zeros((b, n))
        self.coll = np.zeros((b, n))
        self.rewards = np.zeros((b, n))
        self.totals = np.zeros(b)
        self.ended = np.zeros(b, bool)
        self.seeds = [0] * b
        self.crashes: list[list] = [[] for _ in range(b)]
        self.width = core.layout.width

    def _restart(self, b: int, seed) -> None:
        """World b at step 0 of a new episode, as ``SwarmEnv.reset(seed=seed)`` starts it."""
        from swarmphys.core.physics.world import check_start, start_positions
        from swarmphys.spec.seeding import generator

        env = self.venv.envs[b]
        episode, env._np_random = episode_seed(seed, env._np_random, self.sc)
        env._np_random_seed = episode if seed is not None or env._np_random_seed is None \
            else env._np_random_seed
        check_start(self.sc, generator(episode, "formation"), self.space)
        pos = start_positions(self.sc, generator(episode, "formation"))
        leader, has, _ = env.core.sim.leader.estimate_all(pos, np.ones(len(pos), bool))
        self.worlds.restart(b, pos, np.where(has, np.hypot(*(pos - leader).T), 0.0))
        self.seeds[b] = episode
        self.crashes[b] = []

    def reset(self, seed, options):
        venv = self.venv
        seeds = [None] * venv.num_envs if seed is None else \
            [seed + i for i in range(venv.num_envs)] if isinstance(seed, int) else list(seed)
        if len(seeds) != venv.num_envs:
            raise ValueError(f"seed: a list of {venv.num_envs} seeds, found {len(seeds)}")
        refuse_options(options, self.sc)
        for b, s in enumerate(seeds):
            self._restart(b, s)
        self.ended[:] = False
        self.worlds.step()
        obs, infos = self._settle(np.zeros(venv.num_envs, bool))
        return obs, infos

    def step(self, a: np.ndarray):
        from swarmphys.core.paths import compiled_step, whole_run

        w, core = self.worlds, self.core
        resetting = self.ended.copy()
        stepping = ~resetting
        robots, m_before = w.idx.copy(), w.m.copy()
        point, led_before = w.point.copy(), w.led.copy()
        tx, ty, radius = core._target_xyr
        bad_b, bad_k = vector_actions(a, stepping, w.idx, w.m, w.mine, core.max_speed,
                                      core._limit, tx, ty, radius, self.commands, self.before)
        if bad_b >= 0:
            i = int(w.idx[bad_b, bad_k])
            raise ValueError(f"{core.names[i]}: action {tuple(a[bad_b, i].tolist())} is not "
                             "finite")
        if resetting.any():
            for b in np.flatnonzero(resetting).tolist():
                self._restart(b, None)
        w.mode[:] = np.where(stepping, compiled_step.STEP, compiled_step.SENSE)
        w.step(self.commands)
        if w.tally.any():   # the collision term, as Reward.collision_term computes it
            self.coll[:] = 0.0
            for b in np.flatnonzero(stepping & w.tally.any(axis=(1, 2))).tolist():
                mb = int(m_before[b])
                self.coll[b, :mb] = self.reward.collision_term(w.tally[b][robots[b, :mb]], mb)
        else:
            self.coll[:] = 0.0
        crashed = w.ints[:, whole_run.N_CRASH] > 0
        for b in np.flatnonzero(crashed).tolist() if crashed.any() else ():
            steps = int(w.ints[b, whole_run.STEPS])
            self.crashes[b] += [(steps, int(i)) for i in
                                w.crash_robots[b, :w.ints[b, whole_run.N_CRASH]].tolist()]
        obs, infos = self._settle(stepping, robots, m_before)
        code = np.where(stepping, w.ints[:, whole_run.CODE], 0)
        term = (code == 1) | (code == 2)
        trunc = (code == 3) | (code == 4)
        done = term | trunc
        self.ended[:] = done
        infos["alive"][done] = False
        infos["rewards"], infos["_rewards"] = self.rewards.copy(), stepping.copy()
        if not stepping.any():
            del infos["rewards"], infos["_rewards"]
        for b in np.flatnonzero(done).tolist() if done.any() else ():
            infos = self.venv._add_info(infos, {"report": self._report(
                b, point[b] if led_before[b] else None)}, b)
        return obs, self.totals.copy(), term, trunc, infos

    def _settle(self, stepped, robots=None, m_before=None):
        """Observations of every world and rewards of the stepped ones, with the
        ``alive`` info."""
        w = self.worlds
        if robots is None:
            robots, m_before = w.idx, np.zeros(len(stepped), np.int64)
        obs = np.empty((len(stepped), w.n, self.width), np.float32)
        rows = np.empty((len(stepped), w.n), bool)
        bad_b, bad_k = vector_settle(stepped, robots, m_before, w.pos, w.status,
                                     w.arrival_step, w.ints[:, 0].copy(), self.consts,
                                     self.before, self.coll, w.idx, w.m, w.readings, w.mine,
                                     w.est, w.has, w.applied, self.rewards, self.totals, obs,
                                     rows)
        if bad_b >= 0:
            mb = int(m_before[bad_b])
            raise ValueError(f"reward: expected {mb} finite numbers, found "
                             f"{self.rewards[bad_b, robots[bad_b, :mb]]!r}")
        return obs, {"alive": rows, "_alive": np.ones(len(stepped), bool)}

    def _report(self, b: int, leader) -> dict:
        """World b's report, as its SwarmEnv gives it in the info of its episode's end."""
        from swarmphys.core.paths import whole_run
        from swarmphys.output.report import build_report, deterministic_part

        w = self.worlds
        sim = self.venv.envs[b].core.sim
        sim.scenario = self.sc.model_copy(update={"seed": self.seeds[b]})
        ints = w.ints[b]
        whole_run.outcome(sim, ints[whole_run.STEPS], ints[whole_run.CODE], w.status[b],
                          w.arrival_step[b], self.crashes[b], w.counts[b, 0], w.counts[b, 1],
                          w.floats[b, whole_run.MIN_SEP], w.floats[b, whole_run.SPEED_SUM],
                          ints[whole_run.SPEED_COUNT], ints[whole_run.SPREAD_STEPS],
                          ints[whole_run.ROBOT_STEPS], ints[whole_run.WITHOUT],
                          ints[whole_run.MAX_SUB], leader)
        return deterministic_part(build_report(sim))


def _unrecorded(make):
    """``make`` of a world that keeps no record of its actions for copies (a vector
    env's B worlds would keep B records; nothing copies them)."""
    return functools.partial(_make_unrecorded, make)


def _make_unrecorded(make):
    env = make()
    env.core.record = False
    return env


class _Pool:
    """Worker processes, each stepping a contiguous chunk of the worlds in turn."""

    def __init__(self, make, num_envs: int, workers: int, mode: AutoresetMode) -> None:
        edges = np.linspace(0, num_envs, workers + 1).round().astype(int)
        self.chunks = [(int(lo), int(hi)) for lo, hi in zip(edges[:-1], edges[1:])]
        ctx = mp.get_context("spawn")
        self.pipes, self.procs = [], []
        for lo, hi in self.chunks:
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_worker, args=(child, make, hi - lo, mode.value),
                               daemon=True)
            proc.start()
            child.close()
            self.pipes.append(parent)
            self.procs.append(proc)
        self.call("ping", [None] * workers)  # every world built (or its error raised)

    def call(self, what: str, args: list) -> list:
        for pipe, arg in zip(self.pipes, args):
            pipe.send((what, arg))
        out, error = [], None
        for pipe in self.pipes:
            ok, value = pipe.recv()
            if not ok and error is None:
                error = value
            out.append(value)
        if error is not None:
            raise error
        return out

    def close(self) -> None:
        for pipe in self.pipes:
            try:
                pipe.send(("close", None))
                pipe.close()
            except OSError:
                pass
        for proc in self.procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.terminate()
        self.pipes, self.procs = [], []


def _worker(pipe, make, n: int, mode: str) -> None:
    """A chunk of n worlds, stepped in turn with ``SyncVectorEnv.step``'s per-world rule
    of autoreset mode ``mode``; each world's result goes back as it is, for the parent
    to batch in world order."""
    envs, ended = [], np.zeros(n, bool)
    try:
        envs = [make() for _ in range(n)]
        error = None
    except Exception as e:  # noqa: BLE001 - sent to the parent, raised there
        error = e
    mode = AutoresetMode(mode)
    while True:
        what, arg = pipe.recv()
        if what == "close":
            break
        try:
            if error is not None:
                raise error
            if what == "ping":
                out = None
            elif what == "reset":
                seeds, options, mask = arg
                out = []
                for k, env in enumerate(envs):
                    if mask[k]:
                        out.append(env.reset(seed=seeds[k], options=options))
                        ended[k] = False
                    else:
                        out.append(None)
            else:
                out = []
                for k, env in enumerate(envs):
                    final = None
                    if mode == AutoresetMode.NEXT_STEP and ended[k]:
                        obs, info = env.reset()
                        reward, term, trunc = 0.0, False, False
                    else:
                        if mode == AutoresetMode.DISABLED and ended[k]:
                            raise ValueError("step: a world's episode has ended and autoreset "
                                             "is disabled; reset it with options={"
                                             "'reset_mask': ...}")
                        obs, reward, term, trunc, info = env.step(arg[k])
                        if mode == AutoresetMode.SAME_STEP and (term or trunc):
                            final = {"final_obs": obs, "final_info": info}
                            obs, info = env.reset()
                    ended[k] = term or trunc
                    out.append((obs, reward, term, trunc, info, final))
            pipe.send((True, out))
        except Exception as e:  # noqa: BLE001 - sent to the parent, raised there
            pipe.send((False, e))
    for env in envs:
        env.close()
