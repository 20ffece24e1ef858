"""The small-swarm step (swarmphys.core.paths.small) gives the general step's numbers bit for bit.

Each run goes twice, through the small-swarm step and with it switched off
(``Simulation(step="general")``), and everything a run writes is compared exactly: the report
(less its timings), every event row, every step's positions, statuses, leader and
readings. Scenarios the module does not model go to the general step."""

import functools
import json

import numpy as np
import pytest
from scenario_helpers import scenario

from swarmphys import Simulation, load_scenario
from swarmphys.core.paths import small
from swarmphys.core.swarm.controller import Controller
from swarmphys.core.swarm.end_rules import EndRules
from swarmphys.output.report import build_report
from swarmphys.spec import scenario as spec
from swarmphys.spec.behaviors import BehaviorParams, register_behavior, unregister_behavior
from swarmphys.spec.catalog import builtin_path


def record(name: str, overrides: list[str], small_path: bool, monkeypatch) -> dict:
    rows: list[dict] = []
    sim = Simulation(load_scenario(builtin_path(name), overrides), record_trajectory=True,
                     event_sink=rows.extend, step="small" if small_path else "general")
    assert (sim.small is not None) is small_path, small.refusal(sim)
    sim.run()
    report = build_report(sim)
    for timing in ("wall_time_s", "steps_per_second", "step_path"):
        report.pop(timing)
    return {"report": json.dumps(report, sort_keys=True), "events": rows,
            **sim.trajectory.arrays(), "steps": sim.steps, "end": sim.end_reason}


@pytest.mark.parametrize(("name", "overrides"), [
    ("square9", []),                                         # arrivals (remove), stall
    ("paper/square9", ["max_steps=700"]),                    # jitter, crash speed, no walls
    ("corridor", ["max_steps=400"]),                         # walls
    ("square9", ["target.on_arrival=stop", "stall.steps=60",  # parked robots, a short stall
                 "behaviors.keep_distance.weight=0.5", "behaviors.keep_distance.distance=0.5"]),
    ("square9", ["target.on_arrival=continue", "behaviors.avoid_collision.mode=repulsive",
                 "behaviors.keep_distance.weight=0.3", "max_steps=400"]),   # own D_ref
    ("crowd100", ["robots.count=64", "max_steps=120"]),      # the largest small swarm
])
def test_the_small_step_gives_the_general_bits(name, overrides, monkeypatch):
    fast = record(name, overrides, True, monkeypatch)
    general = record(name, overrides, False, monkeypatch)
    assert fast["steps"] > 100
    assert fast["report"] == general["report"]
    assert fast["events"] == general["events"]
    for key in ("positions", "status", "leader", "readings"):
        a, b = fast[key], general[key]
        assert a.shape == b.shape and a.dtype == b.dtype
        assert a.tobytes() == b.tobytes(), key   # NaN rows of removed robots included


@pytest.mark.slow  # 0.3 s or more in a warm quick run (testing.md)
def test_the_cases_cover_every_end_and_arrival():
    """The runs above end for every reason the small step decides (a check of the
    cases, so that the comparison is not vacuous)."""
    ends = {}
    for name, ov in [("square9", []), ("corridor", ["max_steps=400"]),
                     ("square9", ["target.on_arrival=continue", "target.radius=5",   # at 3 cm/s
                                  "max_steps=400"])]:
        sim = Simulation(load_scenario(builtin_path(name), ov))
        assert sim.small is not None
        sim.run()
        ends[sim.end_reason] = sim
    assert set(ends) == {"stall", "max_steps", "all_arrived"}
    assert (ends["stall"].arrival_step >= 0).sum() > 0


def test_the_small_step_fills_the_stall_rules_window():
    """The small step books each step's positions into ``Stall.ring`` in its own compiled
    pass: after k steps the window is the general step's, row k mod (window + 1) is the
    last step's positions, and the rows before the run are the start."""
    from swarmphys.core.swarm.end_rules import Stall

    def after(step: str, k: int):
        sim = Simulation(load_scenario(builtin_path("square9"), ["stall.steps=5"]), step=step)
        start = sim.world.positions().copy()
        for _ in range(k):
            sim.step()
        stall = next(r for r in sim.end_rules.rules if isinstance(r, Stall))
        return sim, stall.ring.copy(), start

    fast, ring, start = after("small", 3)
    general, want, _ = after("general", 3)
    assert fast.small is not None and general.small is None
    assert ring.shape == (6, 9, 2) and ring.tobytes() == want.tobytes()
    assert ring[3].tobytes() == fast.positions.tobytes()
    assert (ring[4:] == start).all() and not (ring[3] == start).all()
    fast, ring, _ = after("small", 8)                 # the window wrapped round
    assert ring[8 % 6].tobytes() == fast.positions.tobytes()


def test_the_pairwise_sum_is_numpys():
    rng = np.random.default_rng(3)
    for n in range(129):
        for _ in range(5):
            a = rng.lognormal(0, 4, n)
            want = float(a.sum())
            assert small.pairwise_sum(a, n) == want
            assert small.pairwise_sum.py_func(a, n) == want


FIXED = {"type": "circle", "center": [2.5, 0.4], "radius": 0.1}


def simulation(*, lidar: str = "fast", controller=Controller, end_rules=EndRules.of,
               step: str = "auto", **sections) -> Simulation:
    return Simulation(scenario(**sections), lidar=lidar, controller=controller,
                      end_rules=end_rules, step=step)


def _custom_rules(sc, pos):
    return EndRules.of(sc, pos, stall=False)


class _MyController(Controller):
    pass


@pytest.mark.parametrize(("sections", "kwargs", "why"), [
    ({"arena": {"size": [8.0, 6.0]},
      "robots": {"count": 65, "formation": {"type": "grid", "center": [4, 3],
                                            "spacing": 0.3}}}, {}, "65 robots"),
    ({"physics": {"contacts": "kinematic"}}, {}, "contacts"),
    ({"physics": {"substep_rule": "closing"}}, {}, "substep rule closing"),
    ({}, {"lidar": "segment"}, "segment lidar"),
    ({"robots": {"lidar": {"noise": 0.01}}}, {}, "noise"),
    ({"robots": {"lidar": {"dropout": 0.1}}}, {}, "dropout"),
    ({"robots": {"lidar": {"frame": "robot"}}}, {}, "robots.lidar.frame"),
    ({"robots": {"lidar": {"angle_start": -1.0, "angle_end": 1.0}}}, {}, "robots.lidar.angle"),
    ({"faults": [{"kind": "fail", "robot": 0, "step": 5}]}, {}, "faults"),
    ({"communication": {"range": 1.0}}, {}, "communication"),
    ({"communication": {"loss": 0.1}}, {}, "communication"),
    ({"leader": {"type": "robot", "id": 0}}, {}, "RobotLeader"),
    ({"robots": [{"count": 1, "formation": {"type": "explicit", "positions": [[1.0, 1.0]]}},
                 {"count": 1, "formation": {"type": "explicit", "positions": [[2.0, 1.0]]}}]},
     {}, "groups"),
    ({"robots": {"waypoints": [[3.0, 1.0]]}}, {}, "robots.waypoints"),
    ({"robots": {"name": "a"}}, {}, "robots.name"),
    ({"leader": {"type": "virtual", "scope": "swarm"}}, {}, "leader.scope"),
    # a list's entries by index, in the dotted style of the errors
    ({"obstacles": [FIXED, {**FIXED, "center": [3.0, 1.6], "motion": {"angular_velocity": 1.0}}]},
     {}, "obstacles.1.motion (not modelled here)"),
    ({"obstacles": [{**FIXED, "pushable": {"mass": 1.0}}]}, {}, "obstacles.0.pushable"),
    ({"obstacles": [FIXED, {"random": {"count": 1, "size": 0.1, "region": [[2.0, 0.0],
                                                                           [3.0, 0.5]]}}]},
     {}, "obstacles.1: a RandomObstacles"),
])
def test_what_it_does_not_model_goes_to_the_general_step(sections, kwargs, why):
    sim = simulation(**sections, **kwargs)
    reason = small.refusal(sim)
    assert sim.small is None and reason is not None and why in reason


def test_the_scenarios_own_end_rules_only():
    assert simulation().small is not None
    assert simulation(end_rules=_custom_rules).small is not None   # the rules, less stall

    class Rules(EndRules):
        pass

    sim = simulation(end_rules=lambda sc, pos: Rules(EndRules.of(sc, pos).rules))
    assert sim.small is None and "end rules" in small.refusal(sim)


def _run(make, small_path: bool, monkeypatch, steps: int) -> dict:
    """What a Simulation made by ``make(step)`` writes over ``steps`` steps, on either path."""
    sim = make("small" if small_path else "general")
    assert (sim.small is not None) is small_path, small.refusal(sim)
    for _ in range(steps):
        sim.step()
    report = build_report(sim)
    for timing in ("wall_time_s", "steps_per_second", "step_path"):
        report.pop(timing)
    return {"report": json.dumps(report, sort_keys=True), "sim": sim,
            **{k: v.tobytes() for k, v in sim.trajectory.arrays().items()}}


def test_another_controller_keeps_the_general_behaviors_phase(monkeypatch):
    """A controller other than the built-in one keeps the general behaviors phase (its
    own ``command``) inside the small step, with the general step's bits."""
    seen = []

    class Halved(_MyController):
        def command(self, obs):
            seen.append(len(obs.positions))
            return 0.5 * super().command(obs)

    def make(step):
        return Simulation(scenario(robots={"count": 4, "formation": {
            "type": "grid", "center": [1.0, 1.0], "spacing": 0.3}}, max_steps=60,
            behaviors={"move_to_goal": {"weight": 1.0}, "avoid_collision": {"weight": 1.0}}),
            controller=Halved, record_trajectory=True, step=step)

    fast = _run(make, True, monkeypatch, 60)
    assert fast["sim"].small is not None and not fast["sim"].small.compiled
    assert "controller Halved" in small.controller_refusal(fast["sim"])
    assert seen and set(seen) == {4}
    general = _run(make, False, monkeypatch, 60)
    assert {k: v for k, v in fast.items() if k != "sim"} == \
        {k: v for k, v in general.items() if k != "sim"}
    assert fast["sim"].steps == 60 and np.abs(fast["sim"].command).max() > 0


def test_a_behavior_registered_from_python_keeps_the_general_behaviors_phase(monkeypatch):
    class SpinParams(BehaviorParams):
        speed: float = 0.1

    @register_behavior("spin_small_test", SpinParams)
    def spin(obs, p):
        rel = obs.positions - obs.target
        return p.speed * np.stack([-rel[:, 1], rel[:, 0]], axis=1)

    def make(step):
        return Simulation(scenario(robots={"count": 3, "formation": {
            "type": "explicit", "positions": [[1.0, 1.0], [1.4, 1.2], [0.7, 0.6]]}},
            behaviors={"spin_small_test": {"weight": 1.0},
                       "move_to_goal": {"weight": 0.5}}), record_trajectory=True, step=step)

    try:
        fast = _run(make, True, monkeypatch, 40)
        assert fast["sim"].small is not None and not fast["sim"].small.compiled
        assert "spin_small_test" in small.controller_refusal(fast["sim"])
        general = _run(make, False, monkeypatch, 40)
    finally:
        unregister_behavior("spin_small_test")
    assert {k: v for k, v in fast.items() if k != "sim"} == \
        {k: v for k, v in general.items() if k != "sim"}
    assert simulation().small.compiled and small.controller_refusal(simulation()) is None


def test_a_key_it_does_not_know_goes_to_the_general_step():
    """A feature added to the format later (here: pretend ``arena.walls`` is one, a path
    whose model lacks it) is refused where it is set away from its default, and the
    other runs stay on the path; a block type the model lacks is refused by name."""

    class Narrow(small.SmallStep):
        model = small.MODEL.narrowed({spec.Arena: {"walls"}, spec.CircleObstacle: None})

    default = spec.Arena.model_fields["walls"].default
    plain = simulation(arena={"size": [8.0, 6.0], "walls": default})
    assert Narrow.refusal(plain) is None and plain.small is not None
    walled = simulation(arena={"size": [8.0, 6.0], "walls": not default})
    assert small.SmallStep.refusal(walled) is None and walled.small is not None
    assert Narrow.refusal(walled) == "arena.walls (not modelled here)"
    circle = simulation(arena={"size": [8.0, 6.0], "walls": default},
                        obstacles=[{"type": "circle", "center": [4.0, 3.0], "radius": 0.3}])
    assert circle.small is not None
    assert Narrow.refusal(circle) == "obstacles.0: a CircleObstacle"


def test_each_path_declares_its_model_and_says_why_not():
    """The paths' public answers: the general one models everything, the small and the
    compiled ones name the first thing outside their models; a forced path outside
    its model is a UsageError with that reason."""
    from swarmphys.errors import UsageError

    rigid = simulation()
    assert rigid.refusal("general") is None and rigid.refusal("small") is None
    assert rigid.refusal("compiled") == "contacts other than kinematic"
    assert rigid.step_path == "small" and isinstance(rigid.path, small.SmallStep)
    noisy = simulation(robots={"lidar": {"noise": 0.01}})
    assert noisy.refusal("small") == "lidar noise or dropout"
    assert noisy.step_path == "general" and noisy.small is None
    with pytest.raises(UsageError, match="step 'small' does not model this run: lidar noise"):
        simulation(robots={"lidar": {"noise": 0.01}}, step="small")
    with pytest.raises(UsageError, match="path 'auto'"):
        rigid.refusal("auto")


# --- the learning environments: their policy controller on the small step ---------------

def _env_record(kind: str, name: str, overrides: list[str], policy: str, small_path: bool,
                monkeypatch, **env_kwargs) -> list[str]:
    """Everything ``reset`` and ``step`` return over two episodes (seeds 5 and 6) of
    ``name`` through the env, one JSON line each (observations as bytes): ``policy``
    "builtin" feeds the built-in controller's commands, "random" seeded random actions."""
    from swarmphys.envs import SwarmEnv, parallel_env

    sc = load_scenario(builtin_path(name), overrides)
    rng = np.random.default_rng(1)
    ctl, speed = Controller(sc), sc.robots.max_speed
    out: list[str] = []

    def line(*parts):
        text = json.dumps(parts, sort_keys=True, default=lambda o: (
            o.tobytes().hex() if isinstance(o, np.ndarray) else repr(o)))
        for path in ("small", "general"):   # a final report's step_path names the path
            text = text.replace(f'"step_path": "{path}"', '"step_path": "-"')
        out.append(text)

    with monkeypatch.context() as m:
        if not small_path:   # the environment's own Simulation, on the general path
            m.setattr("swarmphys.envs._core.Simulation",
                      functools.partial(Simulation, step="general"))
        env = parallel_env(sc, **env_kwargs) if kind == "parallel" else SwarmEnv(sc, **env_kwargs)
        for seed in (5, 6):
            line(*env.reset(seed=seed))
            assert (env.sim.small is not None) is small_path, small.refusal(env.sim)
            going = True
            while going:
                alive = np.flatnonzero(env.sim.active)
                act = (ctl.command(env.sim.sensed) / speed if policy == "builtin"
                       else rng.uniform(-1.2, 1.2, (len(alive), 2)))
                if kind == "parallel":
                    result = env.step({f"robot_{i}": act[k] for k, i in enumerate(alive)})
                    going = bool(env.agents)
                else:
                    full = np.zeros((sc.robots.count, 2))
                    full[alive] = act
                    result = env.step(full)
                    going = not (result[2] or result[3])
                line(*result, env.state())
            assert env.sim.small is None or not env.sim.small.compiled
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "name", "overrides", "policy", "kwargs"), [
    ("parallel", "square9", [], "builtin", {}),                      # arrivals, stall
    ("parallel", "paper/square9", ["max_steps=150"], "random", {}),  # collisions, crashes
    ("parallel", "square9", ["target.on_arrival=stop", "max_steps=250"], "random",
     {"residual": True, "keep_finished": True}),
    ("gym", "corridor", ["max_steps=200"], "builtin", {}),           # walls, SwarmEnv
])
def test_the_envs_give_the_general_bits_on_the_small_step(kind, name, overrides, policy,
                                                          kwargs, monkeypatch):
    pytest.importorskip("pettingzoo")
    fast = _env_record(kind, name, overrides, policy, True, monkeypatch, **kwargs)
    general = _env_record(kind, name, overrides, policy, False, monkeypatch, **kwargs)
    assert len(fast) > 100
    assert fast == general
    text = "".join(fast)
    assert '"report"' in text or kind == "gym"
    if name == "paper/square9":
        assert '"category"' in text   # some step's infos carry collision events


@pytest.mark.parametrize("reading", [
    ["behaviors.avoid_collision.falloff=inverse_square", "behaviors.avoid_collision.rays=sum"],
    ["behaviors.avoid_collision.falloff=linear", "behaviors.avoid_collision.side=obstacles"],
    ["robots.clip=avoid_collision"],
    ["robots.clip=move_to_goal", "behaviors.avoid_collision.mode=repulsive",
     "behaviors.avoid_collision.rays=sum"],
])
def test_the_readings_of_the_paper_on_the_small_step(reading, monkeypatch):
    """The avoidance readings and ``robots.clip`` go through behaviors/builtin.py's own kernels in
    the small step's pass too: the general step's bits."""
    overrides = [*reading, "max_steps=700"]
    fast = record("paper/square9", overrides, True, monkeypatch)
    general = record("paper/square9", overrides, False, monkeypatch)
    assert fast["report"] == general["report"] and fast["events"] == general["events"]
    for key in ("positions", "status", "leader", "readings"):
        assert fast[key].tobytes() == general[key].tobytes(), key


def test_within_is_hypot_at_the_edge_and_beyond_the_margin():
    """``small.within`` is ``np.hypot(dx, dy) <= radius`` on points a few ulps either side
    of the circle, on tiny, huge, zero, infinite and NaN radii, and on NaN and inf."""
    rng = np.random.default_rng(8)
    radii = (0.0, 1e-300, 1e-141, 1e-140, 0.3, 1.0, 1e140, 1e141, 1e300, np.inf, np.nan)
    edge = 0
    for radius in radii:
        for k in range(400):
            ang = rng.uniform(0, 2 * np.pi)
            d = radius * (1 + rng.integers(-6, 7) * 2.0 ** -52) if k % 4 else \
                rng.choice([0.0, 1e-320, 0.5, 2.0, 1e200, np.inf, np.nan])
            dx, dy = d * np.cos(ang), d * np.sin(ang)
            want = bool(np.hypot(dx, dy) <= radius)
            assert small.within(dx, dy, radius) == want, (dx, dy, radius)
            edge += want and radius == 1.0
    assert 0 < edge < 300   # at radius 1 the edge goes both ways


def test_the_fastest_row_is_the_largest_hypot():
    from swarmphys.core.paths import whole_run

    rng = np.random.default_rng(9)
    for k in range(500):
        v = rng.normal(size=(rng.integers(1, 12), 2)) * 10.0 ** rng.integers(-200, 200)
        if k % 3 == 0:   # near ties: the same speed in other directions, an ulp apart
            s, ang = np.hypot(*v[0]), rng.uniform(0, 2 * np.pi, len(v))
            v = np.stack([np.cos(ang), np.sin(ang)], axis=1) * s * \
                (1 + rng.integers(-3, 4, len(v)) * 2.0 ** -52)[:, None]
        if k % 17 == 0:   # an infinite row: every row's hypot, as before the shortcut
            v[0] = (np.inf, 0.0)
        want = 0.0
        for x, y in v:
            want = max(want, np.hypot(x, y))
        got = whole_run._fastest(np.ascontiguousarray(v))
        assert got == want, (v, got, want)
    assert whole_run._fastest(np.zeros((0, 2))) == 0.0
