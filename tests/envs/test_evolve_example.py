"""examples/evolve_weights.py: its families, its paired statistics, and a tiny run of
each family end to end (a smoke test: no learned score is asserted)."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pettingzoo")
pytest.importorskip("cma")

from swarmphys import load_scenario, scenario_from_data  # noqa: E402
from swarmphys.envs import BehaviorPolicy, evaluate  # noqa: E402
from swarmphys.envs._core import SwarmCore  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "evolve_weights.py"


@pytest.fixture(scope="module")
def ex():
    spec = importlib.util.spec_from_file_location("evolve_weights_example", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def _short(steps):
    sc = load_scenario("paper/square9")
    return scenario_from_data(sc.to_data(), seed=sc.seed, overrides=[f"max_steps={steps}"])


CELL = {"w1": 0.6, "w2": 0.1}


def test_linear_family_starts_at_the_cell(ex):
    """x = 0 (W = 0, b = 0) is the best cell's controller: the same episode, bit for bit."""
    sc = _short(100)
    fam = ex.Linear(sc, CELL)
    assert fam.start.shape == (2 * (12 + 6 + 1),) and not fam.start.any()
    cell = BehaviorPolicy(ex.cell_behaviors(sc, 0.6, 0.1), sc.robots.max_speed)
    a = evaluate(fam.policy(fam.start), sc, [1000]).drop(columns="wall_time_s")
    b = evaluate(cell, sc, [1000]).drop(columns="wall_time_s")
    assert a.equals(b) and a["agent_steps"].item() == 900


def test_linear_residual_adds_tanh_and_caps_at_top_speed(ex):
    sc = _short(10)
    core = SwarmCore(sc)
    core.reset(1000)
    obs, sensed = core.obs, core.sim.sensed
    cell = BehaviorPolicy(ex.cell_behaviors(sc, 0.6, 0.1), sc.robots.max_speed)
    base = cell(obs, sensed)
    k = obs.shape[1]
    w = np.zeros((2, k))
    pol = ex.Policy(ex.cell_behaviors(sc, 0.6, 0.1), 0.3, 0.3, w, np.array([math.atanh(0.5), 0.0]))
    np.testing.assert_allclose(pol(obs, sensed), base + [0.5, 0.0], rtol=0, atol=1e-12)
    # a residual far over the limit: each row is scaled back to length 1 (0.3 m/s)
    pol = ex.Policy(ex.cell_behaviors(sc, 0.6, 0.1), 0.3, 0.3, w, np.array([20.0, 20.0]))
    out = pol(obs, sensed)
    np.testing.assert_allclose(np.hypot(out[:, 0], out[:, 1]), 1.0, rtol=1e-12)
    # φ: a ray that sees nothing (reading 1) is proximity 0; the rest unchanged
    phi = ex.features(obs)
    obs64 = obs.astype(np.float64)
    np.testing.assert_array_equal(phi[:, :12], 1.0 - obs64[:, :12])
    np.testing.assert_array_equal(phi[:, 12:], obs64[:, 12:])
    assert (phi[:, :12] == 0).any() and (phi[:, :12] > 0).any()


def test_weights_family_maps_log10_knobs(ex):
    sc = _short(10)
    fam = ex.Weights(sc, CELL)
    p = fam.params(fam.start)
    assert p == pytest.approx({"w1": 0.6, "gain": 0.001, "w2": 0.1, "speed": 0.1,
                               "w3": 1e-3, "keep_gain": 1.0, "top_speed": 0.3}, rel=1e-12)
    pol = fam.policy(np.log10([2.0, 1e-3, 0.5, 0.2, 0.1, 3.0, 0.05]))
    assert pol.top_speed == pytest.approx(0.05) and pol.max_speed == 0.3
    assert pol.behaviors["avoid_collision"]["weight"] == pytest.approx(2.0)
    assert pol.behaviors["move_to_goal"]["speed"] == pytest.approx(0.2)
    assert pol.behaviors["keep_distance"] == pytest.approx({"weight": 0.1, "gain": 3.0})
    # out of bounds is clipped to the bounds
    assert fam.params(np.full(7, 9.0))["top_speed"] == pytest.approx(0.3)


def test_paired_by_hand(ex):
    p = ex.paired([3, 1, -1, 5], [1, 1, 0, 1])   # differences 2, 0, −1, 4
    assert (p["wins"], p["ties"], p["losses"]) == (2, 1, 1)
    assert p["mean"] == pytest.approx(1.25)
    sd = math.sqrt(((0.75 ** 2) + 1.25 ** 2 + 2.25 ** 2 + 2.75 ** 2) / 3)
    assert p["se"] == pytest.approx(sd / 2)


@pytest.mark.slow
@pytest.mark.parametrize("family", ["linear", "weights"])
def test_tiny_run_end_to_end(ex, family, tmp_path):
    out = tmp_path / "run.json"
    png = tmp_path / "curve.png"
    r = ex.main(["--family", family, "--jobs", "1", "--generations", "2", "--popsize", "2",
                 "--train-seeds", "1", "--test-seeds", "2", "--max-steps", "40",
                 "--plot", str(png), "--json", str(out)])
    saved = json.loads(out.read_text())
    assert saved["family"] == family and saved["generations"] == 2 == len(saved["curve"])
    assert saved["training_episodes"] == 4 and saved["test_seeds"] == [1000, 1001]
    assert png.stat().st_size > 0
    # 40 steps (1.2 m at 0.3 m/s) are too few to arrive: every robot is left behind or
    # collided
    for row in saved["table1"] + [saved["tuned"]]:
        assert row["arrived"] == 0
        assert row["score"] == pytest.approx(row["arrived"] - row["collision_episodes"]
                                             - row["left_behind"])
        assert len(row["per_seed"]) == 2
    p = ex.paired(r["tuned"]["per_seed"], r["best_table1_cell"]["per_seed"])
    assert saved["paired_vs_best_cell"] == pytest.approx(p, nan_ok=True)
    assert saved["best_table1_cell"]["score"] == max(c["score"] for c in saved["table1"])


@pytest.mark.parametrize("option, value, says", [
    ("--plot", "{tmp}/missing/curve.png", "--plot {tmp}/missing/curve.png: the folder "
                                          "{tmp}/missing does not exist"),
    ("--json", "{tmp}/missing/run.json", "--json {tmp}/missing/run.json: the folder "
                                         "{tmp}/missing does not exist"),
    ("--budget-minutes", "-1", "--budget-minutes: expected a number of minutes ≥ 0, "
                               "found -1"),
    ("--budget-minutes", "nan", "--budget-minutes: expected a number of minutes ≥ 0, "
                                "found nan"),
])
def test_bad_options_are_refused_before_any_episode(ex, tmp_path, capsys, monkeypatch,
                                                    option, value, says):
    """A folder that is not there would fail only after the whole run (its results
    lost): refused first, as a bad budget is."""
    monkeypatch.setattr(ex, "load_scenario", lambda *a: pytest.fail("the run started"))
    with pytest.raises(SystemExit) as e:
        ex.main([option, value.format(tmp=tmp_path)])
    assert e.value.code == 2
    assert says.format(tmp=tmp_path) in capsys.readouterr().err


@pytest.mark.parametrize("family, figure", [("weights", "evolve_weights.png"),
                                            ("linear", "evolve_weights_linear.png")])
def test_each_family_plots_to_its_own_figure_by_default(ex, tmp_path, capsys, monkeypatch,
                                                        family, figure):
    """--family linear must not overwrite the weights family's figure (the guide shows
    both); from a folder without docs/assets the default is refused before the run."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(ex, "load_scenario", lambda *a: pytest.fail("the run started"))
    with pytest.raises(SystemExit):
        ex.main(["--family", family])
    assert f"--plot docs/assets/{figure}: the folder docs/assets does not exist" \
        in capsys.readouterr().err
