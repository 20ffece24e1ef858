"""The controller: the weighted sum of behaviors (eq. 1/4), the clip to ``max_speed``,
and a behavior whose output is unusable failing the run cleanly."""

import re

import numpy as np
import pytest
import yaml
from observation_helpers import obs, ring
from scenario_helpers import BASE, merge

from swarmphys import Simulation, register_behavior, scenario_from_data
from swarmphys.core.swarm.controller import Controller, clip_speed
from swarmphys.spec.behaviors import unregister_behavior


def controller(behaviors, max_speed=1.0) -> Controller:
    data = merge(BASE, {"robots": {"max_speed": max_speed}})
    data["behaviors"] = behaviors
    return Controller(scenario_from_data(data))


def test_weighted_sum_of_behaviors():
    # V_goal = 1.0 × (0, 1); V_avoid = 0.05/0.2 along −y (fewer hits clockwise of ray 0)
    c = controller({"move_to_goal": {"weight": 0.2, "speed": 1.0},
                    "avoid_collision": {"weight": 0.5, "gain": 0.05},
                    "keep_distance": {"weight": 0.0}}, max_speed=10.0)
    o = obs(ring(r0=0.2, r1=0.3, r2=0.3), positions=[[0.0, 0.0]], leader=(0.0, 0.0),
            target=(0.0, 3.0))
    np.testing.assert_allclose(c.command(o), [[0.0, 0.2 * 1.0 - 0.5 * 0.25]], atol=1e-12)


def test_weights_scale_linearly():
    o = obs(positions=[[3.0, 4.0]], leader=(0.0, 0.0), target=(0.0, 1.0), ref_distance=[2.0])
    c = controller({"keep_distance": {"weight": 0.25, "gain": 0.5}}, max_speed=10.0)
    np.testing.assert_allclose(c.command(o), [[-0.225, -0.3]], rtol=1e-12)


def test_command_clipped_to_max_speed_keeping_direction():
    c = controller({"move_to_goal": {"weight": 5.0, "speed": 1.0}}, max_speed=0.5)
    o = obs(leader=(0.0, 0.0), target=(3.0, 4.0))
    np.testing.assert_allclose(c.command(o), [[0.3, 0.4]], rtol=1e-12)
    # below the limit, untouched
    c = controller({"move_to_goal": {"weight": 0.1, "speed": 1.0}}, max_speed=0.5)
    np.testing.assert_allclose(c.command(o), [[0.06, 0.08]], rtol=1e-12)


def test_clip_speed_rows_and_zero():
    v = np.array([[3.0, 4.0], [0.0, 0.0], [0.3, 0.4], [-6.0, 8.0]])
    out = clip_speed(v, 1.0)
    np.testing.assert_allclose(out, [[0.6, 0.8], [0.0, 0.0], [0.3, 0.4], [-0.6, 0.8]])
    out = clip_speed(v, np.array([10.0, 1.0, 0.25, 5.0]))
    np.testing.assert_allclose(out, [[3.0, 4.0], [0.0, 0.0], [0.15, 0.2], [-3.0, 4.0]])


# --- a behavior from Python that returns garbage fails the run cleanly --------------------


@pytest.mark.parametrize("output, words", [
    (lambda n: np.full((n, 2), np.nan), "non-finite velocity"),
    (lambda n: np.zeros(n), "shape (2,), expected (2, 2)"),
    (lambda n: np.zeros((n + 1, 2)), "shape (3, 2), expected (2, 2)"),
])
def test_bad_behavior_output_is_a_simulation_error(capsys, tmp_path, output, words):
    from swarmphys.cli import main
    from swarmphys.errors import SimulationError

    @register_behavior("test_garbage")
    def garbage(o, p):
        return output(len(o.positions))

    try:
        data = merge(BASE, {"robots": {"count": 2, "formation": {
            "type": "explicit", "positions": [[1.0, 1.0], [1.5, 1.0]]}}})
        data["behaviors"] = {"test_garbage": {"weight": 1.0}}
        sim = Simulation(scenario_from_data(data))
        with pytest.raises(SimulationError, match=r"behavior 'test_garbage'.*" + re.escape(words)):
            sim.step()
        path = tmp_path / "s.yaml"
        path.write_text(yaml.safe_dump(data))
        assert main(["run", str(path), "--headless"]) == 1
        err = capsys.readouterr().err
        assert "simulation failed: step 1: " in err and words in err
        assert "behavior 'test_garbage'" in err
    finally:
        unregister_behavior("test_garbage")
