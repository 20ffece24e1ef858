"""SwarmVectorEnv: a gymnasium.vector.VectorEnv of B worlds, equal to B SwarmEnvs stepped
in turn with Gymnasium's autoreset (docs/guide/learning.md, "Vector environments")."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.vector import AutoresetMode, VectorEnv  # noqa: E402
from gymnasium.vector.utils import batch_space  # noqa: E402

from swarmphys import load_scenario, scenario_from_data  # noqa: E402
from swarmphys.envs import SwarmEnv, SwarmVectorEnv  # noqa: E402


def sc_small(**over):
    data = {"name": "small", "seed": 3, "max_steps": 12, "arena": {"size": [3.0, 2.0]},
            "robots": {"count": 3, "formation": {"type": "random", "region": [
                [0.3, 0.3], [1.2, 1.7]], "min_separation": 0.3}},
            "target": {"center": [2.5, 1.0], "radius": 0.3},
            "stall": {"steps": 8, "distance": 0.01}}
    data.update(over)
    return scenario_from_data(data)


def test_spaces_metadata_and_make_vec():
    sc = sc_small()
    venv = SwarmVectorEnv(sc, num_envs=4)
    assert isinstance(venv, VectorEnv) and venv.num_envs == 4
    single = SwarmEnv(sc)
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space == batch_space(single.observation_space, 4)
    assert venv.action_space.shape == (4, 3, 2)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert "autoreset_mode" not in SwarmEnv.metadata  # the class's own is left alone
    made = gym.make_vec("swarmphys/square9-v0", num_envs=2,
                        vectorization_mode="vector_entry_point")
    assert isinstance(made, SwarmVectorEnv) and made.observation_space.shape[:2] == (2, 9)


def _by_hand(sc, seeds, actions):
    """B SwarmEnvs stepped in turn, with next-step autoreset written out as Gymnasium's
    docs define it: the step after an episode's end resets that world (no seed), its
    action ignored, reward 0, not terminated nor truncated."""
    envs = [SwarmEnv(sc) for _ in seeds]
    obs = [e.reset(seed=s)[0] for e, s in zip(envs, seeds)]
    ended = [False] * len(envs)
    out = [np.stack(obs)]
    for a in actions:
        rows, rew, term, trunc = [], [], [], []
        for i, e in enumerate(envs):
            if ended[i]:
                o, _ = e.reset()
                r, t, u = 0.0, False, False
            else:
                o, r, t, u, _ = e.step(a[i])
            rows.append(o)
            rew.append(r)
            term.append(t)
            trunc.append(u)
            ended[i] = t or u
        out.append((np.stack(rows), np.array(rew), np.array(term), np.array(trunc)))
    return out


def test_equals_b_single_envs_stepped_in_turn_with_next_step_autoreset():
    sc = sc_small()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.2, 1.2, (40, 3, 3, 2))
    ref = _by_hand(sc, [7, 8, 9], actions)
    venv = SwarmVectorEnv(sc, num_envs=3)
    obs, info = venv.reset(seed=7)
    assert obs.tobytes() == ref[0].tobytes() and info["alive"].shape == (3, 3)
    resets = 0
    for a, (o, r, t, u) in zip(actions, ref[1:]):
        obs, rew, term, trunc, info = venv.step(a)
        assert obs in venv.observation_space
        assert obs.tobytes() == o.tobytes()
        assert rew.dtype == np.float64 and rew.tolist() == r.tolist()
        assert term.tolist() == t.tolist() and trunc.tolist() == u.tolist()
        resets += int((t | u).sum())
    assert resets >= 6  # every world ended more than once: autoresets were compared


def test_same_step_autoreset_gives_the_final_observation_in_info():
    sc = sc_small()
    venv = SwarmVectorEnv(sc, num_envs=2, autoreset_mode="SameStep")
    single = SwarmEnv(sc)
    venv.reset(seed=[4, 5])
    last, _ = single.reset(seed=4)
    for _ in range(12):
        obs, rew, term, trunc, info = venv.step(np.zeros((2, 3, 2)))
        last, r, t, u, _ = single.step(np.zeros((3, 2)))
        if t or u:
            break
    assert term[0] or trunc[0]
    assert info["_final_obs"][0] and info["final_obs"][0].tobytes() == last.tobytes()
    again, _ = single.reset()  # the stream goes on: the next episode is the same world's
    assert obs[0].tobytes() == again.tobytes()


def test_disabled_autoreset_takes_a_reset_mask():
    sc = sc_small(max_steps=3)
    venv = SwarmVectorEnv(sc, num_envs=2, autoreset_mode="Disabled")
    venv.reset(seed=1)
    for _ in range(3):
        last, _, term, trunc, _ = venv.step(np.zeros((2, 3, 2)))
    assert (term | trunc).all()
    obs, _ = venv.reset(options={"reset_mask": np.array([True, False])})
    single = SwarmEnv(sc)
    single.reset(seed=1)
    assert obs[0].tobytes() == single.reset()[0].tobytes()  # world 0: its stream's next
    assert obs[1].tobytes() == last[1].tobytes()  # world 1: left as it was


def test_first_unseeded_reset_uses_the_scenario_seed_per_world():
    sc = sc_small()
    obs, _ = SwarmVectorEnv(sc, num_envs=3).reset()
    for i in range(3):
        assert obs[i].tobytes() == SwarmEnv(sc).reset(seed=sc.seed + i)[0].tobytes()
    assert obs[0].tobytes() != obs[1].tobytes()  # distinct worlds


def test_the_one_action_check_covers_the_batch():
    venv = SwarmVectorEnv(sc_small(), num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"small: actions: expected an array of shape "
                                         r"\(2, 3, 2\) .*found shape \(3, 2\)"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="complex values"):
        venv.step(np.zeros((2, 3, 2), complex))
    with pytest.raises(ValueError, match="num_envs: expected a whole number"):
        SwarmVectorEnv(sc_small(), num_envs=0)


@pytest.mark.slow  # about a minute on the shared machine (a worker pool starts)
def test_bench_section_vector_envs_counts_agent_steps(monkeypatch):
    from swarmphys.tools import bench

    monkeypatch.setattr(bench.vector, "VECTOR_SIZES", (1, 4))  # the bench's own are 1, 16, 256
    rows = bench.vector_envs(quick=True)
    assert [(r["contacts"], r["num_envs"], r["workers"], r["threads"], r["path"])
            for r in rows] == [
        ("kinematic", 1, 1, 1, "compiled"), ("kinematic", 4, 1, 1, "compiled"),
        ("kinematic", 4, 1, 2, "compiled"), ("rigid", 1, 1, 1, "in turn"),
        ("rigid", 4, 1, 1, "in turn"), ("rigid", 4, 2, 1, "workers")]
    for r in rows:
        took = r["cpu_s"] if r["workers"] == 1 else r["wall_s"]
        assert r["agent_steps_per_second"] == pytest.approx(
            9 * r["num_envs"] * r["steps"] / took)
        assert r["steps"] == max(3, 2_000 // r["num_envs"])
    text = "\n".join(bench.format_vector(rows, bench.TARGETS))
    assert "13. vector environments" in text and text.count("\n") == 2 + len(rows)


@pytest.mark.slow  # a pool of worker processes starts for each mode (17 s each at load 7)
@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_worker_processes_give_the_in_process_numbers_and_infos(mode):
    from gymnasium.utils.env_checker import data_equivalence

    sc = sc_small()
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1.2, 1.2, (30, 5, 3, 2))
    here = SwarmVectorEnv(sc, num_envs=5, autoreset_mode=mode)
    pool = SwarmVectorEnv(sc, num_envs=5, autoreset_mode=mode, workers=2)
    try:
        assert here.step_path == "in-process" and pool.step_path == "workers"
        assert pool.worker_chunks == [(0, 2), (2, 5)] and here.worker_chunks == []
        procs = pool.worker_processes
        assert len(procs) == 2 and all(p.is_alive() for p in procs)
        a, b = here.reset(seed=11), pool.reset(seed=11)
        assert data_equivalence(a, b, exact=True)
        ends = 0
        for act in actions:
            x, y = here.step(act), pool.step(act)
            assert data_equivalence(x, y, exact=True)  # obs, rewards, flags and infos
            ends += int((x[2] | x[3]).sum())
        assert ends >= 5
        mask = np.array([False, True, False, False, True])
        a = here.reset(options={"reset_mask": mask.copy()})
        b = pool.reset(options={"reset_mask": mask.copy()})
        assert data_equivalence(a, b, exact=True)
        bad = np.zeros((5, 3, 2))
        bad[3, 1, 0] = np.nan
        with pytest.raises(ValueError, match="robot_1: action .* is not finite"):
            pool.step(bad)  # raised in a worker, re-raised here
    finally:
        pool.close()
    assert not any(p.is_alive() for p in procs)


def test_workers_are_checked():
    with pytest.raises(ValueError, match="workers: expected None or a whole number from 1"):
        SwarmVectorEnv(sc_small(), num_envs=2, workers=3)
    with pytest.raises(ValueError, match="workers: the worlds' frames stay"):
        SwarmVectorEnv(sc_small(), num_envs=2, workers=2, render_mode="rgb_array")


@pytest.mark.slow  # about 45 s each: four spawned processes import swarmphys
@pytest.mark.parametrize("workers", [None, 2])
def test_equals_gymnasiums_own_async_vector_env(workers):
    """As Gymnasium's own test_vector_env_equal compares its Async and Sync vector envs:
    the same spaces, and the same observations, rewards, flags and infos step by step
    under sampled actions, here against AsyncVectorEnv over SwarmEnvs (one process per
    world, Gymnasium's own autoreset)."""
    import functools

    from gymnasium.utils.env_checker import data_equivalence
    from gymnasium.vector import AsyncVectorEnv

    sc = sc_small()
    ref = AsyncVectorEnv([functools.partial(SwarmEnv, sc)] * 3, context="spawn")
    ours = SwarmVectorEnv(sc, num_envs=3, workers=workers)
    try:
        assert ours.observation_space == ref.observation_space
        assert ours.single_observation_space == ref.single_observation_space
        assert ours.action_space == ref.action_space
        assert ours.single_action_space == ref.single_action_space
        assert data_equivalence(ours.reset(seed=0), ref.reset(seed=0), exact=True)
        ref.action_space.seed(0)
        ends = 0
        for _ in range(30):
            a = ref.action_space.sample()
            x, y = ours.step(a), ref.step(a)
            assert data_equivalence(x, y, exact=True)
            ends += int((x[2] | x[3]).sum())
        assert ends >= 3
    finally:
        ref.close()
        ours.close()


def test_the_worlds_keep_no_record_for_copies():
    import copy

    venv = SwarmVectorEnv(sc_small(), num_envs=2)
    venv.reset(seed=0)
    venv.step(np.zeros((2, 3, 2)))
    assert not any(env.core.copyable for env in venv.envs)
    with pytest.raises(TypeError, match="small: a world of a SwarmVectorEnv keeps no record"):
        copy.deepcopy(venv.envs[0])


def _without_step_path(infos: dict) -> dict:
    """``infos`` without the reports' ``step_path``: how a world was stepped (the compiled
    step, or the general one in a SwarmEnv), not what happened."""
    out = dict(infos)
    if "report" in out:
        out["report"] = {k: v for k, v in out["report"].items()
                         if k not in ("step_path", "_step_path")}
    return out


@pytest.mark.slow
@pytest.mark.parametrize("sc", [
    sc_small(physics={"contacts": "kinematic"}, collisions={"crash_speed": 0.2}),
    load_scenario("paper/square9_kinematic", ["max_steps=60", "stall.steps=25"]),
    sc_small(physics={"contacts": "kinematic"}, collisions={"crash_speed": 0.2},
             leader={"type": "virtual", "over": "unarrived"}),
], ids=["small", "square9", "over_unarrived"])
def test_kinematic_worlds_take_the_compiled_step_with_the_single_envs_numbers(sc):
    """Observations, rewards, flags and infos (reports, collisions and crashes included)
    equal Gymnasium's own SyncVectorEnv over B SwarmEnvs, step by step and through
    autoresets."""
    import functools

    from gymnasium.utils.env_checker import data_equivalence
    from gymnasium.vector import SyncVectorEnv

    b, n = 3, sc.robot_count
    ours = SwarmVectorEnv(sc, num_envs=b)
    assert ours.step_path == "compiled"
    ref = SyncVectorEnv([functools.partial(SwarmEnv, sc)] * b)
    x, y = ours.reset(seed=5), ref.reset(seed=5)
    assert data_equivalence(x, y, exact=True)
    rng = np.random.default_rng(2)
    ends = events = 0
    for t in range(90):
        a = rng.uniform(-1.2, 1.2, (b, n, 2)) if t % 3 else np.zeros((b, n, 2))
        x, y = ours.step(a), ref.step(a)
        assert data_equivalence(x[:4], y[:4], exact=True)
        assert data_equivalence(_without_step_path(x[4]), _without_step_path(y[4]),
                                exact=True)
        ends += int((x[2] | x[3]).sum())
        if "report" in x[4]:
            events += int(sum(x[4]["report"]["collisions_total"]["events"]))
            assert set(x[4]["report"]["step_path"][x[4]["_report"]]) == {"compiled"}
    assert ends >= 3 and events > 0


def test_a_non_finite_action_of_the_compiled_step_names_the_robot():
    venv = SwarmVectorEnv(sc_small(physics={"contacts": "kinematic"}), num_envs=2)
    venv.reset(seed=0)
    bad = np.zeros((2, 3, 2))
    bad[1, 2, 1] = np.inf
    with pytest.raises(ValueError, match=r"robot_2: action \(0.0, inf\) is not finite"):
        venv.step(bad)
    with pytest.raises(ValueError, match="threads: expected a whole number"):
        SwarmVectorEnv(sc_small(), num_envs=2, threads=0)
