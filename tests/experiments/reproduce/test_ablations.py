"""Issue 21's "What physics changes": each mechanism beside its ablation on the same
cells and fresh seeds; the statistics by hand, the assets' cells and seeds, and the
guide's table regenerated from ``docs/assets/reproduction/{fresh,physics}/``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from swarmphys.experiments.reproduce import ablations as ab
from swarmphys.experiments.reproduce.paper import W1, W2

ROOT = Path(__file__).resolve().parents[3]
ASSETS = ROOT / "docs" / "assets" / "reproduction"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"


def test_stats_by_hand():
    """Two cells (w2 2.0 and 2.5), two seeds: arrivals (2, 0) and (1, 3)."""
    df = pd.DataFrame({W1: [9.5, 9.5, 9.6, 9.6], W2: [2.0, 2.0, 2.5, 2.5],
                       "seed": [1, 2, 1, 2], "arrived": [2, 0, 1, 3],
                       "last_arrival_step": [200, None, 180, 170]})
    s = ab.stats(df)
    assert s["mean"] == pytest.approx((1.5 + 1.5) / 2)       # seed 1: (2+1)/2, seed 2: (0+3)/2
    assert (s["lo"], s["hi"], s["runs"], s["with_arrival"]) == (1.5, 1.5, 4, 3)
    assert s["share"] == pytest.approx((1.0 + 0.5) / 2)
    assert "rho" not in s                                     # 2 cells with steps: too few
    three = pd.concat([df, pd.DataFrame({W1: [9.9], W2: [2.6], "seed": [1], "arrived": [1],
                                         "last_arrival_step": [160]})])
    s = ab.stats(three)
    assert s["rho"] == pytest.approx(-1.0) and s["rho_cells"] == 3
    assert (s["steps_2"], s["steps_25"]) == (200.0, (175.0 + 160.0) / 2)


@pytest.mark.parametrize("a", ab.ABLATIONS, ids=[a.name for a in ab.ABLATIONS])
def test_each_ablation_is_the_same_cells_and_seeds_as_the_mechanism(a):
    on, off = ab.load(ASSETS, a)
    key = [W1, W2, "seed"]
    assert sorted(off["seed"].unique()) == list(ab.SEEDS)
    assert len(off) == len(a.cells) * len(ab.SEEDS) == len(on)
    pd.testing.assert_frame_equal(on[key].round(3).sort_values(key).reset_index(drop=True),
                                  off[key].round(3).sort_values(key).reset_index(drop=True))
    assert (off["arrived"].to_numpy() != on.sort_values(key)["arrived"].to_numpy()).any()


def test_the_guide_table_is_the_assets():
    assert ab.table_markdown(ASSETS) in GUIDE.read_text(encoding="utf-8")


def _s(a: str, cells) -> tuple[dict, dict]:
    on, off = ab.load(ASSETS, next(x for x in ab.ABLATIONS if x.name == a))
    return ab.stats(ab.cells_of(on, cells)), ab.stats(ab.cells_of(off, cells))


def _m(x: float) -> str:
    return f"{x:.2f}".replace("-", "−")


def test_the_numbers_of_the_prose_are_the_assets():
    """Each number the section's text quotes, rebuilt from the runs it describes."""
    t1, zeros, t2 = ab.TABLE_1_CELLS, ab.ZERO_CELLS, ab.TABLE_2_CELLS
    on, off = _s("rigid_touch", t1)
    z_on, z_off = _s("rigid_touch", zeros)
    k1_on, k1_off = _s("kinematic_touch", t1)
    _, kz_off = _s("kinematic_touch", zeros)
    _, k2_off = _s("kinematic_touch", t2)
    c2_on, c2_off = _s("kinematic_clip", t2)
    _, c1_off = _s("kinematic_clip", t1)
    r2_on, r2_off = _s("rigid_crash", t2)
    paper = ab.paper_steps()
    sentences = [
        f"the same runs bring {off['mean']:.2f} robots a cell instead of {on['mean']:.2f}; "
        f"{off['with_arrival']} of the {off['runs']} runs have an arrival, not "
        f"{on['with_arrival']}",
        f"{z_on['mean']:.2f} robots a cell in {z_on['with_arrival']} of {z_on['runs']} runs, "
        f"and {'none' if z_off['with_arrival'] == 0 else z_off['with_arrival']} once touches "
        "crash",
        f"its Table 1 cells rise to {k1_off['mean']:.2f} robots",
        f"{kz_off['mean']:.2f} robots in the zeros below the ratio rule and "
        f"{k2_off['mean']:.2f} in Table 2's cells",
        f"it loses Table 1 with it: {k1_on['mean']:.2f} robots a cell",
        f"{c2_on['mean']:.2f} robots a cell, against {c2_off['mean']:.2f} with the top speed "
        "raised to 0.6 m/s",
        f"ρ {_m(c2_on['rho'])} and {c2_on['steps_2']:.0f} → {c2_on['steps_25']:.0f} steps with "
        f"the clip, {_m(c2_off['rho'])} and {c2_off['steps_2']:.0f} → "
        f"{c2_off['steps_25']:.0f} without it, where the paper has −0.97 and "
        f"{paper[0]:.0f} → {paper[1]:.0f}",
        f"counts are not: {c2_off['mean']:.2f} robots a cell against 1.30",
        f"({k1_on['mean']:.2f} against {c1_off['mean']:.2f} robots)",
        f"leaves {r2_on['mean']:.2f} robots a cell in {r2_on['with_arrival']} of "
        f"{r2_on['runs']} runs; with no obstacle crash, {r2_off['mean']:.2f} in "
        f"{r2_off['with_arrival']}",
        f"too few cells arrive for ρ ({r2_on['rho_cells']} of 23)",
        f"(ρ {_m(r2_off['rho'])}, {r2_off['steps_2']:.0f} → {r2_off['steps_25']:.0f}), and the "
        f"counts are again too high: {r2_off['mean']:.2f} robots a cell against 1.30",
    ]
    text = " ".join(GUIDE.read_text(encoding="utf-8").split())
    for s in sentences:
        assert s in text, s


def test_the_constants_of_the_prose_are_the_paper_and_the_scenarios():
    """The paper's means and the calibrated scenarios' speeds the section quotes."""
    from swarmphys.experiments.reproduce.paper import TABLE_1, TABLE_2
    from swarmphys.spec.loading import load_scenario

    assert f"{sum(r.arrived for r in TABLE_1) / len(TABLE_1):.2f}" == "4.62"
    assert f"{sum(r.arrived for r in TABLE_2) / len(TABLE_2):.2f}" == "1.30"
    rigid = load_scenario("paper/calibrated_rigid")
    kin = load_scenario("paper/calibrated_kinematic")
    assert f"{rigid.collisions.crash_threshold('robot_obstacle') * 100:.1f}" == "6.2"
    assert f"{kin.collisions.crash_threshold('robot_obstacle') * 1000:.1f}" == "3.0"
    assert (f"{kin.robots.max_speed:.3f}", f"{rigid.robots.max_speed:.2f}") == ("0.196", "0.45")
    text = " ".join(GUIDE.read_text(encoding="utf-8").split())
    for s in ("fit lets a robot touch the obstacle below 6.2 cm/s", "(3.0 mm/s)",
              "top speed, 0.196 m/s", "top speed, 0.45 m/s"):
        assert s in text, s
