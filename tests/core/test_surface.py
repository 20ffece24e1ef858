"""The Python surface beside step/run (SPEC §5): ``Simulation.report()`` is the dict
``--report`` writes, ``Simulation.render(mode)`` works in a step loop, ``swarmphys.World``
is exported."""

import json
import os

import numpy as np
import pytest

import swarmphys
from swarmphys import Simulation, load_scenario
from swarmphys.output.report import TIMING_FIELDS

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def _untimed(r: dict) -> dict:
    return {k: v for k, v in r.items() if k not in TIMING_FIELDS}


def test_report_is_what_run_report_writes(cli, tmp_path):
    out = tmp_path / "r.json"
    assert cli("run", "square9", "--headless", "--quiet", "--set", "max_steps=120",
               "--report", out)[0] == 0
    sim = Simulation(load_scenario("square9", ["max_steps=120"])).run()
    written = json.loads(out.read_text())
    assert _untimed(json.loads(json.dumps(sim.report()))) == _untimed(written)
    assert written["steps"] == 120 == sim.report()["steps"]


def test_report_mid_run_is_the_state_so_far():
    sim = Simulation(load_scenario("square9"))
    for _ in range(10):
        sim.step()
    r = sim.report()
    assert r["steps"] == 10 and r["end_reason"] is None


def test_world_is_exported():
    sim = Simulation(load_scenario("square9"))
    assert isinstance(sim.world, swarmphys.World)
    assert "World" in swarmphys.__all__


pygame = pytest.importorskip("pygame")


def test_render_rgb_array_in_a_step_loop_is_the_drawing_and_changes_nothing():
    from swarmphys.core.records.snapshot import Trail, from_simulation
    from swarmphys.viz.draw import draw_frame, frame_pixels

    sc = load_scenario("square9", ["max_steps=30"])
    drawn, plain = Simulation(sc), Simulation(sc)
    frames, trail = [], Trail()
    while not drawn.done:
        drawn.step()
        frames.append(drawn.render("rgb_array"))
        trail.push(drawn.positions)
    plain.run()
    np.testing.assert_array_equal(drawn.positions, plain.positions)
    assert drawn.report()["min_robot_separation"] == plain.report()["min_robot_separation"]
    # 8 × 6 m arena at the default 800 px wide
    assert frames[0].shape[1] == 800 and frames[0].shape[2] == 3
    assert frames[0].dtype == np.uint8
    assert not np.array_equal(frames[0], frames[-1])  # the robots moved
    surf = pygame.Surface(frames[-1].shape[1::-1])
    draw_frame(surf, sc, from_simulation(drawn), trail.points())
    np.testing.assert_array_equal(frame_pixels(surf), frames[-1])


def test_render_human_draws_a_window_and_returns_none():
    sim = Simulation(load_scenario("square9", ["max_steps=5"]))
    sim.step()
    assert sim.render("human") is None
    assert pygame.display.get_surface() is not None
    sim.close()
    assert not pygame.display.get_init()


def test_render_refuses_an_unknown_mode():
    sim = Simulation(load_scenario("square9"))
    with pytest.raises(swarmphys.SwarmphysError, match="render mode 'ansi': expected one of "
                                                       "rgb_array, human"):
        sim.render("ansi")
