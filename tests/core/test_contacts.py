"""The kinematic contact model (``physics.contacts: kinematic``) and the crash policy
per collision category (``collisions.crash_speed`` as a mapping), SPEC §5."""

import math
from pathlib import Path

import numpy as np
import pytest
from scenario_helpers import explicit, scenario, simulation
from test_determinism import SCENARIO as DETERMINISM_SCENARIO
from test_determinism import run as run_process

from swarmphys import BehaviorParams, Simulation, Status, load_scenario, register_behavior
from swarmphys.core.physics.contacts import KinematicWorld
from swarmphys.errors import ScenarioError
from swarmphys.output.report import deterministic_part
from swarmphys.spec.behaviors import unregister_behavior

ROOT = Path(__file__).resolve().parents[2]
R = 0.1


class ConstParams(BehaviorParams):
    vx: list[float] = []
    vy: list[float] = []


class ToXParams(BehaviorParams):
    x: float = 1.2
    speed: float = 0.5


@pytest.fixture(scope="module", autouse=True)
def behaviors():
    """``const``: active robot row k moves at (vx[k], vy[k]) m/s (0 where not given);
    ``to_x``: every robot drives along x toward the line x = ``x`` at ``speed``."""

    @register_behavior("const", ConstParams)
    def const(obs, p):
        n = len(obs.positions)
        v = np.zeros((n, 2))
        v[:len(p.vx), 0] = p.vx[:n]
        v[:len(p.vy), 1] = p.vy[:n]
        return v

    @register_behavior("to_x", ToXParams)
    def to_x(obs, p):
        v = np.zeros((len(obs.positions), 2))
        v[:, 0] = p.speed * np.sign(p.x - obs.positions[:, 0])
        return v

    yield
    unregister_behavior("const")
    unregister_behavior("to_x")


def driven(positions, vx, vy=(), contacts="kinematic", steps=30, robots=None, **extra):
    extra.setdefault("target", {"center": [0.3, 1.9], "radius": 0.05})   # off every path
    return simulation(robots=explicit(*positions, **(robots or {})),
                      behaviors={"const": {"weight": 1.0, "vx": list(vx), "vy": list(vy)}},
                      physics={"contacts": contacts}, max_steps=steps, **extra)


def test_two_robots_driven_through_each_other_are_one_event_and_one_episode():
    # centres 1.02 m apart closing at 1 m/s: they overlap (gap < 2r = 0.2 m) from
    # step 9 (gap 0.12) to step 12 (gap -0.18) and are apart again at step 13
    sim = driven([(1.0, 1.0), (2.02, 1.0)], vx=[0.5, -0.5])
    gaps = []
    while sim.step():
        p = sim.positions
        gaps.append(abs(p[1, 0] - p[0, 0]) - 2 * R)
    assert [k + 1 for k, g in enumerate(gaps) if g < 0] == [9, 10, 11, 12]
    assert sim.positions[0, 0] > sim.positions[1, 0] + 2 * R   # they went through
    ev = sim.collisions.events
    assert len(ev) == 1
    e = ev[0]
    assert (e.step, e.category, e.robot, e.other, e.episode, e.crash) == \
        (9, "robot_robot", 0, "robot:1", 0, False)
    assert e.normal_speed == pytest.approx(1.0, abs=1e-12)   # 0.5 + 0.5 m/s head-on
    assert e.impulse == 0.0
    assert sim.collisions.counts()["robot_robot"] == {"events": 1, "episodes": 1}
    assert sim.max_substeps == 1   # 2 · 0.5 m/s · 0.1 s / 0.1 m = 1


def test_positions_advance_exactly_by_command_times_dt_and_no_impulse_acts():
    # three robots driven into one another and into an obstacle, with avoidance on
    sim = simulation(robots=explicit((1.0, 1.0), (1.3, 1.05), (1.6, 0.95)),
                     obstacles=[{"type": "circle", "center": [2.2, 1.0], "radius": 0.3}],
                     behaviors={"const": {"weight": 1.0, "vx": [0.9, 0.2, -0.4]},
                                "avoid_collision": {"weight": 1.0, "gain": 0.002}},
                     physics={"contacts": "kinematic"}, max_steps=40)
    assert isinstance(sim.world, KinematicWorld)
    dt = sim.scenario.dt
    while True:
        before = sim.positions.copy()
        if not sim.step():
            break
        moved = before + sim.command * dt
        active = sim.status == Status.ACTIVE
        assert np.array_equal(sim.positions[active], moved[active])
        assert np.array_equal(sim.world.velocities()[active], sim.command[active])
        for body in sim.world.bodies:
            assert body.velocity == (0.0, 0.0) and body.angular_velocity == 0.0
    counts = sim.collisions.counts()
    assert counts["robot_robot"]["events"] >= 2 and counts["robot_obstacle"]["events"] >= 1
    assert all(e.impulse == 0.0 for e in sim.collisions.events)


@pytest.mark.parametrize("speed, substeps", [(0.5, 1), (1.0, 2), (2.4, 5), (5.0, 10)])
def test_substeps_are_what_detection_needs(speed, substeps):
    """No robot moves more than half a radius per substep: ceil(2 v dt / r)."""
    sim = driven([(1.0, 1.0)], vx=[speed], steps=1, robots={"max_speed": 10.0})
    sim.step()
    assert sim.substeps == substeps == max(1, math.ceil(2 * speed * 0.1 / R - 1e-12))


@pytest.mark.parametrize("speed", [2.0, 5.0, 9.0])
def test_a_fast_robot_cannot_jump_over_a_thin_wall(speed):
    # 0.2 to 0.9 m per step, through a wall 1 cm thick: overlap lasts 0.21 m of travel
    sim = driven([(0.5, 1.0)], vx=[speed], steps=12, robots={"max_speed": 10.0},
                 arena={"size": [12.0, 2.0], "walls": False},
                 obstacles=[{"type": "wall", "points": [[1.5, 0.0], [1.5, 2.0]],
                             "thickness": 0.01}])
    sim.run()
    assert sim.positions[0, 0] > 1.7
    assert sim.collisions.counts()["robot_wall"] == {"events": 1, "episodes": 1}


def test_a_fast_robot_cannot_jump_over_another_robot():
    sim = driven([(0.5, 1.0), (1.5, 1.03)], vx=[6.0, 0.0], steps=6,
                 robots={"max_speed": 10.0}, arena={"size": [6.0, 2.0], "walls": False})
    sim.run()
    assert sim.positions[0, 0] > 2.0
    assert sim.collisions.counts()["robot_robot"] == {"events": 1, "episodes": 1}


def test_motor_weak_scales_the_top_speed():
    sim = driven([(1.0, 1.0), (1.0, 1.5)], vx=[1.0, 1.0], steps=5,
                 faults=[{"step": 0, "robot": 1, "kind": "motor_weak", "factor": 0.25}])
    sim.run()
    assert sim.positions[0, 0] == pytest.approx(1.0 + 5 * 0.1)
    assert sim.positions[1, 0] == pytest.approx(1.0 + 5 * 0.025)


def test_a_crashed_robot_stays_where_it_crashed_as_an_obstacle():
    sim = driven([(1.0, 1.0), (1.55, 1.0)], vx=[1.0, 0.0], steps=10,
                 collisions={"crash_speed": {"robot_robot": 0.5}})
    sim.run()
    assert list(sim.status) == [Status.CRASHED, Status.CRASHED]
    # gap 0.35 − 0.1 k m after step k: the overlap begins in step 4, and robot 0 stays there
    assert sim.crashes == [{"step": 4, "robot": 0}, {"step": 4, "robot": 1}]
    assert sim.positions[0, 0] == pytest.approx(1.4)


# --- crash policy per category, both models --------------------------------------------

# every robot drives toward x = 1.2 at 0.5 m/s: robots 0 and 1 meet there head-on,
# robot 2 runs into an obstacle and robot 3 into a wall on its way
CRASH_POSITIONS = [(0.8, 0.5), (1.6, 0.5), (0.6, 1.5), (0.6, 2.5)]
CRASH_OBSTACLES = [{"type": "circle", "center": [1.15, 1.5], "radius": 0.2},
                   {"type": "wall", "points": [[1.0, 2.2], [1.0, 2.8]], "thickness": 0.05}]


@pytest.mark.parametrize("contacts", ["rigid", "kinematic"])
@pytest.mark.parametrize("crash_speed, crashed", [
    (None, set()),
    (0.05, {0, 1, 2, 3}),
    ({"robot_robot": 0.05}, {0, 1}),
    ({"robot_obstacle": 0.05}, {2}),
    ({"robot_wall": 0.05}, {3}),
    ({"robot_robot": None, "robot_obstacle": 0.05, "robot_wall": 0.05}, {2, 3}),
    ({"robot_robot": 5.0, "robot_obstacle": 5.0, "robot_wall": 0.05}, {3}),
])
def test_crash_policy_per_category(contacts, crash_speed, crashed):
    sim = simulation(robots=explicit(*CRASH_POSITIONS), obstacles=CRASH_OBSTACLES,
                     arena={"size": [4.0, 3.0], "walls": False},
                     target={"center": [3.5, 0.3], "radius": 0.05},
                     behaviors={"to_x": {"weight": 1.0}}, physics={"contacts": contacts},
                     collisions={"crash_speed": crash_speed}, max_steps=25).run()
    counts = sim.collisions.counts()
    assert all(counts[c]["events"] >= 1 for c in counts)   # every category touched
    assert {i for i, s in enumerate(sim.status) if s == Status.CRASHED} == crashed
    assert {c["robot"] for c in sim.crashes} == crashed
    first = {e.category: e for e in reversed(sim.collisions.events)}
    # approach speeds: 0.5 + 0.5 m/s head-on, 0.5 m/s into the obstacle and the wall
    expected = {"robot_robot": 1.0, "robot_obstacle": 0.5, "robot_wall": 0.5}
    for c, e in first.items():
        assert e.normal_speed == pytest.approx(expected[c], rel=0.05 if contacts == "rigid"
                                               else 1e-9)
    for e in sim.collisions.events:
        threshold = sim.scenario.collisions.crash_threshold(e.category)
        assert e.crash == (threshold is not None and e.normal_speed > threshold)


def test_crash_speed_mapping_omitted_categories_never_crash_and_number_means_all():
    c = scenario(collisions={"crash_speed": {"robot_wall": 0.2}}).collisions
    assert [c.crash_threshold(k) for k in ("robot_robot", "robot_obstacle", "robot_wall")] \
        == [None, None, 0.2]
    c = scenario(collisions={"crash_speed": 0.3}).collisions
    assert {c.crash_threshold(k) for k in ("robot_robot", "robot_obstacle", "robot_wall")} \
        == {0.3}


def test_crash_speed_mapping_with_an_unknown_category_is_a_clear_error(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("collisions:\n  crash_speed: {robot_robbot: 0.1}\n")
    with pytest.raises(ScenarioError) as e:
        load_scenario(f)
    assert str(e.value) == (f"{f}:2: collisions.crash_speed.robot_robbot: unknown key; "
                            "did you mean 'robot_robot'? expected one of: robot_obstacle, "
                            "robot_robot, robot_wall")


def test_contacts_default_keeps_every_existing_scenario_hash():
    base = scenario()
    explicit_rigid = scenario(physics={"contacts": "rigid"})
    kin = scenario(physics={"contacts": "kinematic"})
    assert base.physics.contacts == "rigid"
    assert base.digest() == explicit_rigid.digest() != kin.digest()
    assert "contacts" not in base.to_data()["physics"]
    assert kin.to_data()["physics"]["contacts"] == "kinematic"


# --- the kinematic twin of the paper scenario ------------------------------------------

def test_paper_kinematic_twin_differs_only_in_the_contact_model():
    rigid = load_scenario(ROOT / "scenarios/paper/square9.yaml")
    kin = load_scenario(ROOT / "scenarios/paper/square9_kinematic.yaml")
    assert kin.physics.contacts == "kinematic"
    a, b = rigid.to_data(), kin.to_data()
    for d in (a, b):
        d.pop("name"), d.pop("description")
        d["physics"].pop("contacts", None)
    assert a == b


@pytest.mark.slow
def test_paper_kinematic_twin_runs():
    sc = load_scenario(ROOT / "scenarios/paper/square9_kinematic.yaml",
                       ["behaviors.move_to_goal.weight=2.0", "behaviors.avoid_collision.weight=8"])
    sim = Simulation(sc).run()
    assert sim.done and sim.steps > 100
    assert sim.max_substeps == 1
    arrived = int((sim.arrival_step >= 0).sum())
    assert 0 < arrived <= 9
    assert sim.collisions.counts()["robot_obstacle"]["events"] >= 1


@pytest.mark.slow
def test_kinematic_runs_are_identical_across_processes(tmp_path):
    (tmp_path / "s.yaml").write_text(DETERMINISM_SCENARIO)
    k = ("--set", "physics.contacts=kinematic")
    a = run_process(tmp_path, "a", "1", *k)
    b = run_process(tmp_path, "b", "2", *k)
    assert deterministic_part(a["report"]) == deterministic_part(b["report"])
    assert a["events"] == b["events"]
    for key in a["trajectory"]:
        assert a["trajectory"][key].tobytes() == b["trajectory"][key].tobytes(), key
    r = a["report"]
    assert r["collisions_total"]["events"] > 0 and r["robots"]["arrived"] > 0
    rigid = run_process(tmp_path, "r", "1")
    assert rigid["trajectory"]["positions"].tobytes() != a["trajectory"]["positions"].tobytes()
