"""IR-SIM's twin of the perf9 world (swarmphys.tools.compare) is the same world, and IR-SIM
fed swarmphys's commands moves the robots the same way (no timing is asserted)."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from swarmphys import Simulation, load_scenario, scenario_from_data
from swarmphys.tools import bench, compare

SQUARE9_V1 = Path(__file__).resolve().parents[2] / "tests" / "data" / "square9_v1.yaml"


def perf9():
    # square9 as it was (top speed 1 m/s, walls): the world the comparison was built on
    return load_scenario(SQUARE9_V1)


def test_the_world_file_is_perf9():
    sc = perf9()
    start = Simulation(sc).world.positions()
    world = compare.irsim_world(sc, start)
    assert len(world["robot"]) == 9
    for robot, (x, y) in zip(world["robot"], start):
        assert robot["state"][:2] == [x, y]
        assert robot["kinematics"] == {"name": "omni"}
        assert robot["shape"] == {"name": "circle", "radius": 0.1}
        assert robot["vel_max"] == [1.0, 1.0]
        lidar, = robot["sensors"]
        assert lidar["number"] == 12 and lidar["range_max"] == pytest.approx(0.6)
        # 12 rays over 330° from −165° to 165°: 30° apart, as swarmphys's 12 rays
        assert lidar["angle_range"] / 11 == pytest.approx(math.radians(30))
    circle, border = world["obstacle"]
    assert circle == {"shape": {"name": "circle", "radius": 0.5}, "state": [4.0, 3.0, 0.0]}
    assert border["shape"]["vertices"] == [[0, 0], [8, 0], [8, 6], [0, 6], [0, 0]]
    assert world["world"]["step_time"] == 0.1 and world["world"]["collision_mode"] == "stop"


CIRCLE = {"type": "circle", "center": [4.0, 3.0], "radius": 0.5}


@pytest.mark.parametrize("obstacle, what", [
    ({"type": "box", "center": [4.0, 3.0], "size": [0.5, 0.5]}, "a box obstacle"),
    ({"type": "polygon", "points": [[4.0, 3.0], [4.5, 3.0], [4.2, 3.5]]}, "a polygon obstacle"),
    ({"type": "wall", "points": [[4.0, 0.0], [4.0, 2.6]], "thickness": 0.1}, "a wall obstacle"),
    ({"random": {"count": 2, "size": 0.2}}, "random obstacles"),
    ({**CIRCLE, "motion": {"angular_velocity": 1.0}}, "a moving circle obstacle"),
    ({**CIRCLE, "pushable": {"mass": 1.0}}, "a pushable circle obstacle"),
])
def test_only_the_shapes_it_knows(obstacle, what):
    """Fixed circles and the border are the shapes it writes (the perf9 world, above);
    any other obstacle is refused by name, never left out of IR-SIM's world."""
    data = yaml.safe_load(SQUARE9_V1.read_text())
    data["obstacles"] = [CIRCLE, obstacle]
    sc = scenario_from_data(data)
    with pytest.raises(ValueError, match=f"no IR-SIM shape here for {what}"):
        compare.irsim_world(sc, Simulation(sc).world.positions())


def test_a_map_is_refused_too(tmp_path):
    Image.fromarray(np.full((60, 80), 255, dtype=np.uint8)).save(tmp_path / "plan.png")
    data = yaml.safe_load(SQUARE9_V1.read_text())
    data["arena"] = {"map": str(tmp_path / "plan.png"), "resolution": 0.1}
    sc = scenario_from_data(data)
    with pytest.raises(ValueError, match="no IR-SIM shape here for a map"):
        compare.irsim_world(sc, Simulation(sc).world.positions())


@pytest.mark.slow
def test_irsim_moves_the_robots_as_swarmphys_does():
    pytest.importorskip("irsim")
    sc = perf9()
    env = compare.irsim_env(compare.irsim_world(sc, Simulation(sc).world.positions(),
                                                 "contact"))
    assert len(env.robot_list) == 9
    lidar = env.robot_list[0].lidar
    assert lidar.number == 12 and lidar.angle_inc == pytest.approx(2 * math.pi / 12)
    r, = compare.side_by_side(sc, 40, 1, ("contact",))
    assert r["steps"] == 40 and r["robots"] == 9
    assert r["swarmphys_ms_per_step"] > 0 and r["irsim_ms_per_step"] > 0
    # 40 steps: every robot travels over half a metre (5 radii); IR-SIM's end within 5 cm
    assert r["least_travelled_m"] > 0.5
    assert r["largest_end_gap_m"] < 0.05


def test_without_irsim_the_section_is_one_line(monkeypatch):
    monkeypatch.setattr(compare, "available", lambda: None)
    assert bench.irsim_comparison(quick=True) is None
    lines = bench.format_irsim(None, bench.TARGETS)
    assert [x for x in lines if x] == ["8. IR-SIM: not measured (pip install 'swarmphys[compare]')"]


@pytest.mark.slow
def test_a_whole_kinematic_run_against_irsim_goes_through_the_compiled_path():
    pytest.importorskip("irsim")
    sc = perf9().model_copy(update={"physics": perf9().physics.model_copy(
        update={"contacts": "kinematic"})})
    r, = compare.side_by_side(sc, 40, 1, ("contact",), whole=True)
    assert r["step_path"] == "compiled" and r["steps"] == 40
    assert r["least_travelled_m"] > 0.5 and r["largest_end_gap_m"] < 0.05
    assert r["ratio"] > 1 and "kernel_ratio" not in r   # one mode: no kernel-alone turn
    rows = compare.side_by_side(sc, 40, 1, ("contact", "stop"), whole=True)
    for r in rows:   # the kernel alone, timed after the first mode's IR-SIM block
        assert r["kernel_ms_per_step"] > 0
        assert r["kernel_ratio"] == pytest.approx(r["irsim_ms_per_step"] / r["kernel_ms_per_step"])
