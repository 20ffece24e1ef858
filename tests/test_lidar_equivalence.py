"""The fast lidar reads exactly what the reference segment-query lidar reads,
and a run's report does not depend on which of the two is used."""

from pathlib import Path

import numpy as np
import pytest
from scenario_helpers import scenario

from swarmphys import Simulation, load_scenario
from swarmphys.output.report import TIMING_FIELDS, build_report
from swarmphys.sensing.lidar import CastLidar, SegmentQueryLidar

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def both_readings(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    spec, r = sim.scenario.robots.lidar, sim.scenario.robots.radius
    idx = np.flatnonzero(sim.active)
    pos = sim.world.positions()[idx]
    return (SegmentQueryLidar(spec, r).scan(sim.world, idx, pos),
            CastLidar(spec, r).scan(sim.world, idx, pos))


def assert_identical(ref: np.ndarray, fast: np.ndarray) -> None:
    assert ref.shape == fast.shape
    same = (ref == fast) | (np.isinf(ref) & np.isinf(fast))
    assert same.all(), f"{(~same).sum()} readings differ: {ref[~same][:3]} vs {fast[~same][:3]}"


@pytest.mark.parametrize("name, steps, every", [
    ("square9", 600, 50), ("corridor", 600, 50), ("crowd100", 240, 40), ("crowd1000", 20, 10)])
def test_shipped_scenarios_read_the_same(name, steps, every):
    sim = Simulation(load_scenario(SCENARIOS / f"{name}.yaml", [f"max_steps={steps}"]),
                     lidar="fast")
    checked = 0
    while True:
        if sim.steps % every == 0:
            ref, fast = both_readings(sim)
            assert_identical(ref, fast)
            checked += np.isfinite(ref).sum()
        if not sim.step():
            break
    assert checked > 0


def test_crowd10000_reads_the_same_at_the_start():
    sim = Simulation(load_scenario(SCENARIOS / "crowd10000.yaml"), lidar="fast")
    sim.step()
    ref, fast = both_readings(sim)
    assert_identical(ref, fast)
    assert np.isfinite(ref).sum() > 10000      # the packed grid sees its neighbours


def random_world(seed: int, count: int) -> dict:
    """Robots scattered on the left, heading through random circles, boxes, polygons and
    walls of every thickness on the right."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(8):
        x, y = rng.uniform(3.8, 6.5), rng.uniform(1.0, 5.0)
        kind = rng.integers(4)
        if kind == 0:
            obstacles.append({"type": "circle", "center": [x, y],
                              "radius": float(rng.uniform(0.1, 0.6))})
        elif kind == 1:
            obstacles.append({"type": "box", "center": [x, y],
                              "size": [float(rng.uniform(0.1, 1)), float(rng.uniform(0.1, 1))],
                              "angle": float(rng.uniform(0, 3))})
        elif kind == 2:
            ang = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 7))))
            rad = rng.uniform(0.2, 0.6)
            obstacles.append({"type": "polygon", "points": [
                [x + rad * np.cos(a), y + rad * np.sin(a)] for a in ang]})
        else:
            pts = [[x, y]] + [[x + float(rng.uniform(-1, 1)), y + float(rng.uniform(-1, 1))]
                              for _ in range(int(rng.integers(1, 3)))]
            obstacles.append({"type": "wall", "points": pts,
                              "thickness": float(rng.choice([0.001, 0.02, 0.1]))})
    return {"arena": {"size": [8.0, 6.0], "walls": True},
            "robots": {"count": count,
                       "formation": {"type": "random", "region": [[0.2, 0.2], [2.6, 5.8]],
                                     "min_separation": 0.05},
                       "radius": 0.1, "lidar": {"rays": int(rng.choice([4, 7, 12, 36])),
                                                "range": float(rng.uniform(0.2, 1.5))}},
            "obstacles": obstacles, "seed": seed, "max_steps": 60,
            "target": {"center": [7.0, 3.0], "radius": 0.5, "on_arrival": "stop"},
            "behaviors": {"move_to_goal": {"weight": 1.0}, "avoid_collision": {"weight": 0.5}},
            "collisions": {"crash_speed": 0.4}}


@pytest.mark.parametrize("seed", range(12))
def test_random_worlds_read_the_same(seed):
    count = int(np.random.default_rng(seed).integers(5, 120))
    sim = Simulation(scenario(**random_world(seed, count)), lidar="fast")
    while True:
        ref, fast = both_readings(sim)
        assert_identical(ref, fast)
        if not sim.step():
            break


def test_robots_with_nothing_in_reach_cast_no_ray():
    # one robot alone in a walled-off-free arena: no candidate at all, all readings none
    sim = Simulation(scenario(), lidar="fast")
    ref, fast = both_readings(sim)
    assert np.isinf(fast).all() and np.isinf(ref).all()


def comparable(sim: Simulation) -> dict:
    rep = build_report(sim)
    for k in (*TIMING_FIELDS, "lidar"):
        rep.pop(k)
    rep["events"] = [vars(e) for e in sim.collisions.events]
    rep["final_positions"] = [[None if np.isnan(v) else v for v in row]
                              for row in sim.world.positions().tolist()]
    return rep


@pytest.mark.parametrize("name, overrides", [
    ("square9", ["max_steps=1200"]),
    ("square9", ["behaviors.avoid_collision.weight=6", "behaviors.move_to_goal.weight=3",
                 "collisions.crash_speed=0.3", "max_steps=800"]),
    ("square9", ["target.on_arrival=stop", "behaviors.move_to_goal.weight=1",
                 "max_steps=800"]),
    ("corridor", ["max_steps=900"]),
])
def test_report_is_the_same_whichever_lidar(name, overrides):
    sc = load_scenario(SCENARIOS / f"{name}.yaml", overrides)
    ref = comparable(Simulation(sc, lidar="segment").run())
    fast = comparable(Simulation(sc, lidar="fast").run())
    assert ref == fast


@pytest.mark.parametrize("seed", [100, 101, 102])
def test_random_world_report_is_the_same_whichever_lidar(seed):
    sc = scenario(**random_world(seed, 40))
    ref = comparable(Simulation(sc, lidar="segment").run())
    fast = comparable(Simulation(sc, lidar="fast").run())
    assert ref["collisions_total"]["events"] > 0 or ref["robots"]["arrived"] > 0
    assert ref == fast
