"""Issue 21's readings table: the grid sees both tables and the band, fits and
evaluations use apart seeds, the assets are what the settings say, and the guide's
table is regenerated from ``docs/assets/reproduction/readings/grid/``."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from swarmphys.experiments.reproduce import readings_table as rt
from swarmphys.experiments.reproduce.band_fits import PARAMS
from swarmphys.experiments.reproduce.paper import TABLE_1, TABLE_1_MEAN, TABLE_2, W1, W2

ROOT = Path(__file__).resolve().parents[3]
ASSETS = ROOT / "docs" / "assets" / "reproduction" / "readings" / "grid"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"
RUN = [n for n in rt.readings() if (ASSETS / n / "start.csv.gz").is_file()]
FIT = [n for n in rt.readings() if (ASSETS / n / "fit.csv.gz").is_file()]
RIGID = ASSETS.parent / rt.FOLDERS["rigid"]
RIGID_RUN = [n for n in rt.readings("rigid") if (RIGID / n / "start.csv.gz").is_file()]
RIGID_FIT = [n for n in rt.readings("rigid") if (RIGID / n / "fit.csv.gz").is_file()]


def _start(scenario: str = rt.SCENARIO) -> dict:
    from swarmphys.cli.common import scenario_file
    from swarmphys.experiments.reproduce.calibrate import start_values
    from swarmphys.spec.loading import read_yaml_file

    return start_values(read_yaml_file(scenario_file(scenario))[1], PARAMS)[0]


START = _start()
"""Every short fit's first trial: the start scenario's own values."""
RIGID_START = _start(rt.SCENARIOS["rigid"])


def test_the_grid_spans_both_tables_and_the_band():
    g = set(rt.grid())
    assert len(rt.GRID_W1) >= 10 and len(rt.GRID_W2) >= 10
    assert {(r.w1, r.w2) for r in (*TABLE_1, *TABLE_2)} <= g and rt.table_2_cells() == 23
    band = [c for c in g if c[0] >= 6 and 2 <= c[1] <= 3.5]
    assert len({c[0] for c in band}) >= 4 and len({c[1] for c in band}) >= 8
    assert min(c[0] for c in g) < 0.3   # claim 5's cells


def test_fit_and_evaluation_seeds_are_apart_and_fresh():
    assert not set(rt.FIT_SEEDS) & set(rt.EVAL_SEEDS)
    assert not set(rt.EVAL_SEEDS) & set(range(1, 9))   # the first fit's and its fresh seeds
    assert set(rt.FITTED) <= set(rt.readings())


def test_every_single_reading_and_pair_was_run():
    assert RUN == list(rt.readings())


@pytest.mark.parametrize("name", RUN)
def test_the_uncalibrated_assets_are_the_grid_at_the_fresh_seeds(name):
    df = rt.load(ASSETS, name, "start")
    meta = json.loads((ASSETS / name / "start.json").read_text())
    assert meta["overrides"] == list(rt.readings()[name]) and meta["general_runs"] == 0
    assert sorted(df["seed"].unique()) == list(rt.EVAL_SEEDS)
    cells = set(zip(df[W1].round(3), df[W2].round(3)))
    assert cells == set(rt.grid()) and len(df) == len(rt.grid()) * len(rt.EVAL_SEEDS)


@pytest.mark.parametrize("name", RIGID_RUN)
def test_the_rigid_assets_are_the_same_grid_and_seeds_on_rigid_bodies(name):
    df = rt.load(RIGID, name, "start")
    meta = json.loads((RIGID / name / "start.json").read_text())
    assert meta["overrides"] == list(rt.readings("rigid")[name])
    assert meta["model"] == "rigid" and meta["scenario"] == rt.SCENARIOS["rigid"]
    assert meta["general_runs"] == len(df)   # rigid runs are never the compiled run's
    assert sorted(df["seed"].unique()) == list(rt.EVAL_SEEDS)
    cells = set(zip(df[W1].round(3), df[W2].round(3)))
    assert cells == set(rt.grid()) and len(df) == len(rt.grid()) * len(rt.EVAL_SEEDS)


def test_the_rigid_table_leaves_out_only_the_kinematic_keys_and_says_why():
    from swarmphys.errors import ScenarioError
    from swarmphys.spec.loading import load_scenario

    rigid = rt.readings("rigid")
    assert set(rt.readings()) - set(rigid) == set(rt.NOT_RIGID) == {"detection_step"}
    assert all(rigid[k] == v for k, v in rt.readings().items() if k in rigid)
    with pytest.raises(ScenarioError, match="kinematic"):
        load_scenario(rt.SCENARIOS["rigid"], list(rt.SINGLES["detection_step"]))
    load_scenario(rt.SCENARIOS["rigid"], [])   # the rigid base itself loads
    assert "physics.detection: step" in rt.NOT_RIGID["detection_step"]


@pytest.mark.parametrize("folder,name", [(ASSETS, n) for n in FIT]
                         + [(RIGID, n) for n in RIGID_FIT])
def test_a_short_fit_starts_at_the_scenario_and_reports_its_best_trial(folder, name):
    trials = pd.read_csv(folder / name / "trials.csv")
    meta = json.loads((folder / name / "fit.json").read_text())
    rigid = folder == RIGID
    assert len(trials) == (meta.get("trials", rt.TRIALS) if rigid else rt.TRIALS)
    if not rigid:
        assert (trials["general_runs"] == 0).all() and meta["general_runs"] == 0
    else:   # every run on the general step; the kinematic row's TPE seed
        assert (trials["general_runs"] == len(rt.known_grid()) * len(rt.FIT_SEEDS)).all()
        assert meta["general_runs"] == len(rt.grid()) * len(rt.EVAL_SEEDS)
        assert meta["model"] == "rigid" and meta["scenario"] == rt.SCENARIOS["rigid"]
        assert meta["sampler_seed"] == list(rt.readings()).index(name)
        assert meta["trials_cpu_s"] == pytest.approx(trials["cpu_s"].sum(), abs=0.1)
        assert meta["overrides"] == list(rt.readings("rigid")[name])
        df = rt.load(folder, name, "fit")
        assert sorted(df["seed"].unique()) == list(rt.EVAL_SEEDS) and len(df) == \
            len(rt.grid()) * len(rt.EVAL_SEEDS)
    best = trials.loc[trials["loss"].idxmin()]
    assert meta["values"] == {p: float(best[p]) for p in PARAMS}
    assert meta["fit_seeds"] == list(rt.FIT_SEEDS)
    first = trials.loc[trials["number"].idxmin()]
    assert first["number"] == 0
    assert {p: first[p] for p in PARAMS} == pytest.approx(RIGID_START if rigid else START)


def test_the_pygame_loop_is_the_default_under_the_clip():
    """``physics.detection: step`` changes nothing below 0.5 m/s (the 0.196 m/s clip)."""
    a, b = rt.load(ASSETS, "default", "start"), rt.load(ASSETS, "detection_step", "start")
    pd.testing.assert_frame_equal(a, b)


@pytest.mark.slow  # a bootstrap and the claims per row: 2 min at load 9
def test_the_guide_table_is_the_assets():
    text = GUIDE.read_text(encoding="utf-8")
    assert f"<!-- readings:table -->\n\n{rt.table_markdown(ASSETS)}\n" in text
    assert RIGID_RUN   # the rigid table is built from rows that were run
    assert (f"<!-- readings:rigid_table -->\n\n{rt.table_markdown(RIGID, 'rigid')}\n"
            f"<!-- /readings:rigid_table -->") in text
    fits = rt.fits_markdown(RIGID, "rigid", RIGID_START)
    assert f"<!-- readings:rigid_fits -->\n\n{fits}\n<!-- /readings:rigid_fits -->" in text
    assert fits.count("not fitted") == len(rt.FITTED) - len(RIGID_FIT)


@pytest.mark.slow
def test_the_guides_words_on_the_rigid_rows_are_the_assets():
    """The sentences under "What the rigid rows show", rebuilt from the rigid rows: every
    row fails claims 3 and 5 on every seed, with at least 16 of 50 low-w1 runs arriving;
    9 of the 17 rows have Table 1 within 1.0 of 4.62; no row reaches ρ ≤ −0.8 and
    ``clip_move_to_goal`` comes nearest; ``clip_avoid_collision`` has the highest log-likelihood."""
    assert RIGID_RUN == list(rt.readings("rigid"))
    m = {n: rt.measures(rt.load(RIGID, n, "start")) for n in RIGID_RUN}
    assert all(v["claims"][c][0] == 0 for v in m.values() for c in (3, 5))
    assert min(v["claim_5"]["with_arrival"] for v in m.values()) == 16
    assert {v["claim_5"]["runs"] for v in m.values()} == {50}
    assert sum(abs(v["table_1_mean"] - TABLE_1_MEAN) <= 1.0 for v in m.values()) == 9
    rho = {n: v["rho"] for n, v in m.items() if v["rho"] == v["rho"]}
    assert min(rho, key=rho.get) == "clip_move_to_goal"
    assert f"{rho['clip_move_to_goal']:.3f}" == "-0.798"
    assert min(rho.values()) > -0.8
    assert max(m, key=lambda n: m[n]["ll"]) == "clip_avoid_collision"
    text = " ".join(GUIDE.read_text(encoding="utf-8").split())
    for words in ("at least 16 of the 50 runs at w1 < 0.3 arrive in every row",
                  "9 of the 17 rows are within 1.0 of 4.62",
                  "No row reaches ρ ≤ −0.8: `clip: move_to_goal` comes nearest (−0.798)",
                  "`clip: avoid_collision` has the highest log-likelihood (−169)"):
        assert words in text


def _script():
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import readings

    return readings


def test_a_rigid_fit_draws_with_its_kinematic_rows_sampler_seed():
    """The rigid rows leave out ``detection_step``; the pairs after it keep their seeds."""
    s = _script()
    assert [s.sampler_seed(n) for n in rt.FITTED] == [0, 5, 3, 16, 17, 4, 2]
    assert all(s.sampler_seed(n) == list(rt.readings()).index(n) for n in rt.FITTED)


def test_a_killed_fit_resumes_with_the_start_run_once_and_fresh_draws(tmp_path):
    from optuna.distributions import FloatDistribution

    s = _script()
    journal, start = tmp_path / "study.journal", {"x": 0.5}
    dist = {"x": FloatDistribution(0.0, 1.0)}
    study = s.open_study(journal, "default", start)
    assert [t.state.name for t in study.trials] == ["WAITING"]
    study.ask(dist)   # the start trial runs, and the process is killed in it
    study = s.open_study(journal, "default", start)
    assert [t.state.name for t in study.trials] == ["FAIL", "WAITING"]
    assert study.trials[1].system_attrs["fixed_params"] == start
    t = study.ask(dist)
    assert t.params == start
    study.tell(t, 1.0)
    first = study.ask(dist).params   # the first drawn trial, killed in its turn
    study = s.open_study(journal, "default", start)
    states = [t.state.name for t in study.trials]
    assert states == ["FAIL", "COMPLETE", "FAIL"] and s.complete(study) == 1
    again = study.ask(dist).params   # no second start; not the killed trial's draw
    assert again != start and again != first
    before = journal.read_bytes()   # reopening writes nothing but the fail marks it needs
    s.open_study(journal, "default", start)
    s.open_study(journal, "default", start)
    assert [t.state.name for t in s.open_study(journal, "default", start).trials] == \
        ["FAIL", "COMPLETE", "FAIL", "FAIL"]
    grown = journal.read_bytes()
    s.open_study(journal, "default", start)
    assert journal.read_bytes() == grown and grown.startswith(before)


def test_the_short_fits_block_says_which_rows_were_not_fitted(tmp_path):
    text = rt.fits_markdown(tmp_path, "rigid", RIGID_START)
    assert text.count("not fitted") == len(rt.FITTED) and "Best on fresh seeds" not in text
    start = text.splitlines()[2]
    assert start.startswith("| start (`paper/calibrated_rigid`) | – | – | 1.13e-03 | 0.72 |")
    assert "| 62.2 |" in start   # the robot–obstacle crash speed, mm/s


def _span(xs, fmt="{:.1f}") -> str:
    lo, hi = fmt.format(min(xs)), fmt.format(max(xs))
    return lo if lo == hi else f"{lo}–{hi}"


@pytest.mark.slow  # each fitted row's measures, twice
def test_the_guides_words_on_the_rigid_short_fits_are_the_assets():
    """The sentences under "What the rigid short fits show", rebuilt from the fitted rows:
    the rows whose fit kept the start; which crash speed each other fit lowers, the runs
    at w1 < 0.3 and Table 1 falling in every such row, the refits that reach ρ ≤ −0.8,
    the two rows with most targets met, the CPU."""
    from swarmphys.experiments.reproduce.band_fits import target_checks

    fitted = [n for n in rt.FITTED if n in RIGID_FIT]
    assert fitted == list(rt.FITTED[:len(fitted)])   # run in FITTED's order
    meta = {n: json.loads((RIGID / n / "fit.json").read_text()) for n in fitted}
    stayed = [n for n in fitted if meta[n]["best_trial"] == 0]   # no trial beat the start
    a = {n: rt.row_measures(RIGID, n, "start") for n in fitted}
    b = {n: rt.row_measures(RIGID, n, "fit") for n in fitted}
    assert all(b[n] == a[n] for n in stayed)
    fitted, everything = [n for n in fitted if n not in stayed], fitted
    values = {n: {k: v * 1e3 for k, v in meta[n]["values"].items()} for n in fitted}
    ro, rr = RIGID_START["crash_robot_obstacle"] * 1e3, RIGID_START["crash_robot_robot"] * 1e3
    lowered = [n for n in fitted if values[n]["crash_robot_obstacle"] < ro / 10]
    others = [n for n in fitted if n not in lowered]
    assert all(values[n]["crash_robot_robot"] < rr / 2 for n in others)
    low = ([a[n]["claim_5"]["with_arrival"] for n in fitted],
           [b[n]["claim_5"]["with_arrival"] for n in fitted])
    assert all(x > y for x, y in zip(*low))
    t1 = ([a[n]["table_1_mean"] for n in fitted], [b[n]["table_1_mean"] for n in fitted])
    assert all(x > y for x, y in zip(*t1))
    assert all(b[n]["mae"] > a[n]["mae"] for n in fitted)   # "the mae rises"
    assert [n for n in fitted if b[n]["claims"][5][0] < 4] == ["rays_sum"]
    assert len(everything) < len(rt.FITTED) or "were not fitted" not in GUIDE.read_text()
    assert not [n for n in rt.readings("rigid")
                if rt.row_measures(RIGID, n, "start")["rho"] <= -0.8]
    reach = [n for n in fitted if b[n]["rho"] <= -0.8]
    assert reach and all("clip_avoid_collision" in n for n in reach)
    met = {n: sum(ok for _, ok, _ in target_checks(b[n], "rigid")) for n in everything}
    best = sorted(everything, key=lambda n: (-met[n], -b[n]["ll"]))[:2]
    text = " ".join(GUIDE.read_text(encoding="utf-8").split())
    words = [
        *(f"`{n.replace('+', '` + `')}`: no trial beat the start on its fit seeds (loss "
          f"{pd.read_csv(RIGID / n / 'trials.csv')['loss'].min():.3f}), so its refit is its "
          "uncalibrated row" for n in stayed),
        f"{len(lowered)} of the {len(fitted)} refits that moved lower the robot–obstacle crash "
        f"speed, from the twin's {ro:.1f} mm/s to "
        f"{_span([values[n]['crash_robot_obstacle'] for n in lowered])} mm/s",
        *(f"`{n.replace('+', '` + `')}` raises it to {values[n]['crash_robot_obstacle']:.1f} "
          f"mm/s and lowers the robot–robot one instead, to "
          f"{values[n]['crash_robot_robot']:.1f} mm/s (from {rr:.1f})" for n in others),
        f"the runs arriving at w1 < 0.3 fall from {_span(low[0], '{}')} of 50 to "
        f"{_span(low[1], '{}')}",
        f"Table 1 falls in every row, to {_span(t1[1], '{:.2f}')} robots (from "
        f"{_span(t1[0], '{:.2f}')})",
        f"ρ ≤ −0.8, which no uncalibrated rigid row reaches, is reached by {len(reach)} "
        "refits, each with `clip: avoid_collision`: " + ", ".join(
            f"`{n.replace('+', '` + `')}` ({b[n]['rho']:.2f})" for n in reach)
        .replace("(-", "(−"),
        "The two rows with the best fresh-seed result are "
        + " and ".join(f"`{n.replace('+', '` + `')}` ({met[n]} of "
                       f"{len(target_checks(b[n], 'rigid'))} targets)" for n in best)]
    cpu = sum(meta[n]["trials_cpu_s"] + meta[n]["cpu_s"] for n in everything)
    words.append(f"{cpu / 60:.0f} CPU-minutes for the {len(everything)} rows")
    for w in words:
        assert w in text, w
