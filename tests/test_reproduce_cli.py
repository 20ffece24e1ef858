"""``swarmphys reproduce`` end to end on a tiny grid, and its bad-input paths."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from swarmphys.cli import main
from swarmphys.experiments.reproduce import PAPER_SCENARIO
from swarmphys.experiments.reproduce.paper import W1, W2

TINY = ["--w1", "0.5,4", "--w2", "0.3,2", "--seeds", "2", "--set", "max_steps=120",
        "--jobs", "1", "--quiet"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro")
    assert main(["reproduce", "--out", str(out), *TINY]) == 0
    return out


def test_writes_every_output(tiny):
    names = {p.name for p in tiny.iterdir()}
    assert {"results.csv", "table1.md", "table2.md", "claims.md", "claims.json", "run.json",
            "README.md", "figure6.png", "figure7.png", "figure8.png", "figure9.png",
            "heatmap_arrived.png", "heatmap_steps.png", "collisions.png"} <= names


def test_results_have_one_row_per_run_and_seed(tiny):
    df = pd.read_csv(tiny / "results.csv")
    assert len(df) == 2 * 2 * 2
    assert sorted(set(zip(df[W1], df[W2]))) == [(0.5, 0.3), (0.5, 2.0), (4.0, 0.3), (4.0, 2.0)]
    assert df.groupby([W1, W2])["seed"].nunique().eq(2).all()
    assert (df["steps"] <= 120).all()
    meta = json.loads((tiny / "run.json").read_text())
    assert meta["runs"] == 8 and meta["w1"] == [0.5, 4.0] and len(meta["seeds"]) == 2
    assert meta["overrides"] == ["max_steps=120"]
    from swarmphys import load_scenario

    assert meta["scenario_hash"] == load_scenario(PAPER_SCENARIO, ["max_steps=120"]).digest()


def test_seeds_jitter_the_start(tiny):
    """Different seeds start from different (jittered) positions, so runs differ."""
    df = pd.read_csv(tiny / "results.csv")
    one = df[(df[W1] == 4.0) & (df[W2] == 2.0)]
    assert one["mean_speed"].nunique() == 2


def test_check_prints_the_seven_verdicts(tiny, capsys):
    assert main(["reproduce", "--check", "--out", str(tiny)]) == 0
    out = capsys.readouterr().out
    for n in range(1, 8):
        assert f"claim {n}: " in out
    claims = json.loads((tiny / "claims.json").read_text())
    assert [c["number"] for c in claims] == list(range(1, 8))
    assert all(c["verdict"] in ("holds", "does not hold", "not testable") for c in claims)


def test_check_without_results_is_a_usage_error(tmp_path, capsys):
    assert main(["reproduce", "--check", "--out", str(tmp_path)]) == 2
    assert "results.csv does not exist" in capsys.readouterr().err


def test_check_on_another_sweeps_results_is_a_one_line_error(tiny, tmp_path, capsys):
    other = tmp_path / "other"
    other.mkdir()
    df = pd.read_csv(tiny / "results.csv")
    df.drop(columns=W2).rename(columns={W1: "robots.count"}).to_csv(other / "results.csv",
                                                                     index=False)
    assert main(["reproduce", "--check", "--out", str(other)]) == 2
    err = capsys.readouterr().err
    assert err == (f"error: {other / 'results.csv'}: not the results of `swarmphys reproduce`: "
                   f"it sweeps robots.count, the experiment sweeps exactly {W1} (w1) and "
                   f"{W2} (w2)\n")
    df.drop(columns="robot_robot_episodes").to_csv(other / "results.csv", index=False)
    assert main(["reproduce", "--check", "--out", str(other)]) == 2
    assert "lacks the metric columns robot_robot_episodes" in capsys.readouterr().err


def test_bad_override_exits_2_before_running(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["reproduce", "--out", str(out), "--set", "robots.count=-1"]) == 2
    assert "robots.count" in capsys.readouterr().err
    assert not (out / "results.csv").exists()


def test_bad_weight_list_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["reproduce", "--out", str(tmp_path), "--w1", "a,b"])
    assert e.value.code == 2


def test_paper_scenario_is_the_papers_setup():
    from swarmphys import load_scenario

    sc = load_scenario(PAPER_SCENARIO)
    assert sc.robots.count == 9 and sc.robots.formation.type == "grid"
    assert sc.robots.lidar.rays == 12
    assert sc.robots.formation.jitter > 0
    assert len(sc.obstacles) == 1
    assert set(sc.behaviors) >= {"avoid_collision", "move_to_goal"}
    assert sc.behaviors["avoid_collision"]["mode"] == "perpendicular"
    assert sc.leader.type == "virtual"


def test_sensitivity_table_has_a_column_per_variant(tmp_path):
    from swarmphys.experiments.reproduce import sensitivity

    text = sensitivity(tmp_path, variants={"short": ("max_steps=60",),
                                           "short, long lidar": ("max_steps=60",
                                                                 "robots.lidar.range=1.0")},
                       w1s=(0.5, 4.0), w2s=(0.3, 2.0), seeds=2, jobs=1, progress=False)
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[0].startswith("| Claim | short (`max_steps=60`) | short, long lidar")
    assert len(rows) == 1 + 7 + 2
    assert all(r.count("|") == 4 for r in rows)
    assert sorted(p.name for p in (tmp_path / "sensitivity").iterdir()) == [
        "sensitivity.md", "short.csv", "short__long_lidar.csv"]
