"""Issue 21's band-aware fits: the settings that keep the headline out of sample (fit
seeds apart from evaluation seeds, held-out blocks out of the fit), the block measures
by hand, and the guide's tables regenerated from ``docs/assets/reproduction/band_fit/``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from swarmphys.experiments.reproduce import band_fits as bf
from swarmphys.experiments.reproduce import fit
from swarmphys.experiments.reproduce.paper import TABLE_1_MEAN, TABLE_2, W1, W2, known_cells

ROOT = Path(__file__).resolve().parents[3]
ASSETS = ROOT / "docs" / "assets" / "reproduction" / "band_fit"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"
FITTED = [r for r in bf.READINGS if (ASSETS / r / "fresh_best.csv.gz").is_file()]
SUMMED = [r for r in bf.READINGS if (ASSETS / "summed" / r / "fresh_best.csv.gz").is_file()]


def test_fit_seeds_and_evaluation_seeds_are_apart():
    assert not set(bf.FIT_SEEDS) & set(bf.EVAL_SEEDS)
    assert not set(bf.EVAL_SEEDS) & set(range(1, 9))   # the first fit's and its fresh seeds


def test_the_fit_cells_see_the_band_and_leave_the_blocks_out():
    cells, held = bf.fit_cells()
    blocks = [fit.parse_block(b) for b in bf.HOLD_OUT]
    assert not [c for c in cells if any(fit.in_block(c, b) for b in blocks)]
    assert held and all(any(fit.in_block(c, b) for b in blocks) for c in held)
    assert len(cells) + len(held) == 1000
    band = [c for c in cells if fit.in_block(c, fit.BAND) and c.steps is None]
    assert len(band) >= 250          # of the sample's 300 band zeros, some are held out
    t2 = {(r.w1, r.w2) for r in TABLE_2}
    assert sum((c.w1, c.w2) in t2 for c in cells) == 20   # ρ needs 18 of them


def test_block_measures_by_hand():
    """Two known cells in a block, 2 seeds: (9.5, 2.0), listed with 2 robots, and the
    zero (9.7, 2.0); arrivals (2, 0) and (1, 1)."""
    df = pd.DataFrame({W1: [9.5, 9.5, 9.7, 9.7, 1.0], W2: [2.0, 2.0, 2.0, 2.0, 0.1],
                       "seed": [1, 2, 1, 2, 1], "arrived": [2, 0, 1, 1, 3],
                       "last_arrival_step": [244.2, None, 300, 310, 5000]})
    m = bf.block_measures(df, (9.0, 10.0, 2.0, 2.0))
    # (9.5, 2.0): paper 222 steps, ours 244.2: 10 %; no run at w1 < 0.3
    assert m["steps_err"] == pytest.approx(0.1)
    assert m["listed_mean"] == pytest.approx(1.0) and m["paper_listed_mean"] == 2
    assert (m["low_w1_runs"], m["low_w1_arrivals"]) == (0, 0)
    assert (m["cells"], m["listed"]) == (2, 1)
    assert m["mae"] == pytest.approx(abs(1.0 - 2))
    assert m["zero_mean"] == pytest.approx(1.0)
    assert m["arrival_cells"] == pytest.approx((2 + 1) / 2)   # seed 1: both cells, seed 2: one
    ll = (math.log((1 + 0.1) / (2 + 1.0)) + math.log((0 + 0.1) / (2 + 1.0))) / 2
    assert m["ll_per_cell"] == pytest.approx(ll)
    assert m["ll"] == pytest.approx(2 * ll)
    low = pd.DataFrame({W1: [0.1, 0.1, 0.2], W2: [0.3, 0.3, 0.3], "seed": [1, 2, 1],
                        "arrived": [0, 2, 0], "last_arrival_step": [None, 900, None]})
    m = bf.block_measures(low, (0.1, 1.0, 0.3, 0.3))
    assert (m["low_w1_runs"], m["low_w1_arrivals"]) == (3, 1)


def test_convergence_and_profile_tables_by_hand():
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    from band_fit import convergence

    trials = pd.DataFrame({"number": [2, 0, 1, 3], "loss": [5.0, 9.0, 20.0, 7.0],
                           "state": ["COMPLETE", "COMPLETE", "PRUNED", "COMPLETE"],
                           "cpu_s": [1.0, 2.0, 3.0, 4.0]})
    c = convergence(trials)
    assert list(c["number"]) == [0, 1, 2, 3]
    assert list(c["best_so_far"]) == [9.0, 9.0, 5.0, 5.0]   # a pruned trial never counts
    assert list(c["cpu_s_so_far"]) == [2.0, 5.0, 6.0, 10.0]
    prof = pd.DataFrame({"param": ["gain"] * 2, "offset": [-0.1, 0.1],
                         "value": [0.001, 0.002], "best_value": [0.0015] * 2,
                         "best_loss": [100.0] * 2, "loss": [101.0, 104.0]})
    md = bf.profile_markdown({"fit A": prof})
    assert "| fit A | `gain` | 0.0015 | +1.0 | +4.0 | 0.001 … 0.0015 |" in md


def test_trials_summary_spread_and_ranges_by_hand():
    trials = pd.DataFrame({"number": range(5), "state": ["COMPLETE"] * 4 + ["PRUNED"],
                           "loss": [1.0, 1.001, 2.0, 3.0, 5.0], "cpu_s": [10.0] * 5,
                           **{p: [1.0, 2.0, 3.0, 4.0, 5.0] for p in bf.PARAMS}})
    s = bf.trials_summary(trials, top=2)
    assert (s["trials"], s["complete"], s["pruned"], s["cpu_s"]) == (5, 4, 1, 50.0)
    assert s["best"]["number"] == 0
    assert s["top"]["gain"] == (1.0, 2.0)
    assert s["top_loss"] == (1.0, 1.001)
    # δ = 1.92 / fit cells ≈ 0.002: the first two trials are within it
    assert s["ranges"]["ranges"]["gain"] == (1.0, 2.0)


def _check_fit_assets(folder: Path, reading: str) -> tuple[pd.DataFrame, pd.Series]:
    """The study's best complete trial is what was run on every known cell at the fresh
    seeds, on the compiled path: (trials, best trial)."""
    trials = pd.read_csv(folder / "trials.csv")
    meta = json.loads((folder / "fresh_best.json").read_text())
    done = trials[trials["state"] == "COMPLETE"]
    best = done.loc[done["loss"].idxmin()]
    assert meta["values"] == {p: float(best[p]) for p in bf.PARAMS}
    assert meta["overrides"] == list(bf.READINGS[reading])
    assert meta["general_runs"] == 0 and (trials["general_runs"] == 0).all()
    runs = pd.read_csv(folder / "fresh_best.csv.gz")
    assert sorted(runs["seed"].unique()) == list(bf.EVAL_SEEDS)
    assert runs.groupby([W1, W2]).ngroups == len(known_cells()) == meta["cells"]
    assert len(runs) == len(known_cells()) * len(bf.EVAL_SEEDS)
    return trials, best


@pytest.mark.parametrize("reading", FITTED)
def test_the_assets_are_the_fit_and_fresh_seeds(reading):
    folder = ASSETS / reading
    _check_fit_assets(folder, reading)
    lines = pd.read_csv(folder / "lines_best.csv")
    assert sorted(zip(lines[W1], lines[W2], lines["seed"])) == sorted(
        (w1, w2, s) for w1, w2 in bf.line_cells() for s in bf.EVAL_SEEDS)
    # the split of the episodes adds up to the report's robot–robot episodes
    assert (lines["robot_robot_moving_episodes"] + lines["with_wreck"]
            == lines["robot_robot_episodes"]).all()


def test_claim_7_lines_by_hand():
    """Lines w1/w2 = 1, 2, 3, 5 at w2 = 0.5 … 3 on the 0.1 grid, w1 ≤ 10."""
    cells = bf.line_cells()
    assert (3.0, 3.0) in cells and (9.0, 3.0) in cells and (10.0, 2.0) in cells
    assert (15.0, 3.0) not in cells and (12.5, 2.5) not in cells
    assert len(cells) == 6 + 6 + 6 + 4


@pytest.mark.slow
def test_the_guides_band_fit_tables_are_the_assets():
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    from band_fit import doc_blocks

    text = GUIDE.read_text(encoding="utf-8")
    blocks = doc_blocks()
    for name, body in blocks.items():
        assert f"<!-- band:{name} -->\n\n{body}\n<!-- /band:{name} -->" in text
    # the referee's answer: both models' five candidates in one table, at the guide's top
    answer = text.index("<!-- band:answer -->")
    assert text.index("## The answer, on seeds no fit saw") < answer < text.index(
        "## Contact models") < text.index("<!-- band:targets -->")
    assert blocks["answer"].splitlines()[0].count("kinematic: ") == 3
    assert blocks["answer"].splitlines()[0].count("rigid: ") == 3   # the clip's refit only
    assert "first rigid twin, `clip: avoid_collision`" not in blocks["answer"]


@pytest.mark.parametrize("reading", SUMMED)
def test_the_summed_fits_assets_are_the_fit_and_fresh_seeds(reading):
    """The summed-loss study's best complete trial is what was run on the fresh seeds,
    over every known cell, on the compiled path; its sessions ran 2 processes."""
    folder = ASSETS / "summed" / reading
    trials, best = _check_fit_assets(folder, reading)
    sessions = json.loads((folder / "fit.json").read_text())["sessions"]
    assert sessions[0]["jobs"] == 2 and set(trials["worker"].dropna()) == {0, 1}
    assert len(trials) >= 200
    if (folder / "profile.csv").is_file():
        prof = pd.read_csv(folder / "profile.csv")
        assert set(prof["param"]) <= set(bf.PARAMS)
        assert (prof["best_loss"] == best["loss"]).all()
        assert (prof["general_runs"] == 0).all()


def test_verdict_says_what_is_missed_and_by_how_much():
    m = {"arrival_cells": {"mean": 100.0, "max": 156}, "mae": 1.5, "table_1_mean": 4.0,
         "rho": math.nan, "rho_cells": 12, "steps_err": 0.08,
         "claim_5": {"with_arrival": 0, "runs": 1000},
         "claims": {1: (5, 5, True), 2: (3, 5, True), 7: (0, 1, False)}}
    text = bf.verdict_markdown({"fit A": m})
    assert "max 156 (mean 100.0) against ≤ 78, 4.0 × the paper's 39" in text.split("Missed")[1]
    assert "mae 1.50 against ≤ 1.2 (+0.30)" in text.split("Missed")[1]
    assert "Table 1 mean 4.00 against 4.62 ± 1 (-0.62)" in text.split("Missed")[0]
    assert "ρ not reported (12 of 23" in text and "steps error 8.0% against" in text
    assert "claim 2 on fewer than 4 of 5 seeds" in text and "claim 7" not in text


def test_the_uncapped_runs_numbers_in_the_guide_are_its_trials():
    """The guide's account of the summed loss without the steps cap: 81 trials, the best
    one arriving nowhere (mae 2.79, recall 0) with a lower summed nll than the start's."""
    t = pd.read_csv(ASSETS / "summed" / "uncapped_default_trials.csv")
    done = t[t["state"] == "COMPLETE"]
    best, start = done.loc[done["loss"].idxmin()], t[t["number"] == 0].iloc[0]
    assert (best["recall"], best["zero_mean"]) == (0.0, 0.0)
    numbers = (len(t), f"{best['mae']:.2f}", f"{best['nll_sum']:,.0f}".replace(",", " "),
               f"{start['nll_sum']:,.0f}".replace(",", " "))
    assert numbers == (81, "2.79", "2 197", "2 240")
    text = GUIDE.read_text(encoding="utf-8")
    assert ("81 trials of the default\n  reading, stopped) found the model that arrives "
            "nowhere") in text
    assert ("(mae 2.79, recall 0), and a summed nll of 2 197\n  "
            "against the start scenario's 2 240") in text


RIGID = ASSETS / "summed" / "rigid"
FIRST_RIGID_TRIALS = {0: 2552.37, 1: 5903.33, 2: 2510.37, 3: 30258.21, 4: 3828.05,
                      5: 5972.37, 6: 2404.83, 7: 30236.46}
"""The rigid study's complete trials of its first session (stop 28's 14 finished trials:
these 8 complete, 8–13 pruned), as its assets had them before it was resumed."""


def test_the_resumed_rigid_study_keeps_its_first_trials():
    """Resumed on the same journal: the first session's trials are still its members
    with their losses; the two its killed workers left RUNNING are FAIL, not lost from
    the count; every session ran 2 processes, the second with new worker numbers (new
    sampler seeds); the convergence table is the trials'."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    from band_fit import convergence

    trials = pd.read_csv(RIGID / "trials.csv")
    first = trials[trials["number"] < 14]
    assert list(first["state"]) == ["COMPLETE"] * 8 + ["PRUNED"] * 6
    done = first[first["state"] == "COMPLETE"]
    assert dict(zip(done["number"], done["loss"].round(2))) == FIRST_RIGID_TRIALS
    assert set(trials.loc[trials["number"].isin([14, 15]), "state"]) == {"FAIL"}
    sessions = json.loads((RIGID / "fit.json").read_text())["sessions"]
    assert len(sessions) >= 2 and all(s["jobs"] == 2 for s in sessions)
    assert sessions[-1]["trials_total"] == len(trials) == trials["number"].max() + 1
    # each session its own worker numbers (so its own sampler seeds): 0-1, 2-3, 4-5, ...
    assert set(trials["worker"].dropna()) == set(range(2 * len(sessions)))
    assert [s.get("first_worker", 0) for s in sessions] == list(range(0, 2 * len(sessions), 2))
    assert len(trials) > 16 + 20          # the second session ran trials of its own
    c = pd.read_csv(RIGID / "convergence.csv")
    assert c["best_so_far"].tolist() == convergence(trials)["best_so_far"].tolist()
    assert c["best_so_far"].iloc[-1] == trials.loc[trials["state"] == "COMPLETE",
                                                   "loss"].min()


RIGID_STUDIES = [r for r in bf.RIGID_FITS
                 if (ASSETS / "summed" / r / "fresh_best.csv.gz").is_file()]


@pytest.mark.parametrize("study", RIGID_STUDIES)
def test_the_rigid_best_and_start_ran_on_fresh_seeds(study):
    """``fresh_best`` is the rigid study's best complete trial and ``fresh_start`` its
    trial 0 (``paper/calibrated_rigid``'s own values, under the study's reading), each
    on every known cell at the evaluation seeds, on rigid bodies; claim 7's lines at
    the same seeds."""
    folder = ASSETS / "summed" / study
    trials = pd.read_csv(folder / "trials.csv")
    done = trials[trials["state"] == "COMPLETE"]
    for name, trial in (("best", done.loc[done["loss"].idxmin()]),
                        ("start", trials[trials["number"] == 0].iloc[0])):
        meta = json.loads((folder / f"fresh_{name}.json").read_text())
        assert meta["values"] == {p: float(trial[p]) for p in bf.PARAMS}
        assert (meta["scenario"], meta["overrides"]) == (
            "paper/calibrated_rigid", list(bf.RIGID_FITS[study][1]))
        assert meta["seeds"] == list(bf.EVAL_SEEDS) and meta["cells"] == len(known_cells())
        assert meta["general_runs"] == len(known_cells()) * len(bf.EVAL_SEEDS)
        runs = pd.read_csv(folder / f"fresh_{name}.csv.gz")
        assert len(runs) == len(known_cells()) * len(bf.EVAL_SEEDS)
        assert runs.groupby([W1, W2]).ngroups == len(known_cells())
        assert sorted(runs["seed"].unique()) == list(bf.EVAL_SEEDS)
        lines = pd.read_csv(folder / f"lines_{name}.csv")
        assert sorted(zip(lines[W1], lines[W2], lines["seed"])) == sorted(
            (w1, w2, s) for w1, w2 in bf.line_cells() for s in bf.EVAL_SEEDS)
        assert (lines["robot_robot_moving_episodes"] + lines["with_wreck"]
                == lines["robot_robot_episodes"]).all()


CLIP = ASSETS / "summed" / "rigid_clip_avoid_collision"
"""The rigid study under ``robots.clip=avoid_collision``."""


def test_the_rigid_clip_study_is_appended_with_its_reading():
    """The second rigid study comes after every earlier study, so their sampler seeds
    (their place in ``[*READINGS, *RIGID_FITS]`` + 100 a worker) stay as they ran; it is
    the rigid twin under ``robots.clip=avoid_collision``, on rigid targets."""
    order = [*bf.READINGS, *bf.RIGID_FITS]
    assert order.index("rigid") == 5 and order.index("rigid_clip_avoid_collision") == 6
    assert bf.scenario_of("rigid_clip_avoid_collision") == "paper/calibrated_rigid"
    assert bf.overrides_of("rigid_clip_avoid_collision") == ("robots.clip=avoid_collision",)
    assert bf.model_of("rigid_clip_avoid_collision") == "rigid"
    assert bf.MORE_STARTS == {"rigid_clip_avoid_collision": ("rigid",)}


def test_the_short_fits_grid_holds_held_out_cells_so_its_best_is_no_start():
    """The short fit of the readings table (``readings.py --model rigid fit``) ran on the
    grid's 159 known cells: 27 of them lie in the held-out blocks (Table 1's w2 = 0.3 row
    w1 0.1–1.0: 6 cells; the Table 2 block w1 7.5–8.9 × w2 2.0–2.6: 3 w1 × 7 w2), so its
    best trial may not seed a study that keeps those blocks out."""
    from swarmphys.experiments.reproduce import readings_table as rt

    blocks = [fit.parse_block(b) for b in bf.HOLD_OUT]
    held = [c for c in rt.known_grid() if any(fit.in_block(c, b) for b in blocks)]
    assert len(rt.known_grid()) == 159 and len(held) == 6 + 3 * 7
    assert all(s in {*bf.READINGS, *bf.RIGID_FITS} for v in bf.MORE_STARTS.values()
               for s in v)   # only band_fit studies: fit cells at the fit seeds


def test_a_new_study_enqueues_its_start_then_the_other_studies_best():
    """``first_trials``: the start scenario's values, then for a study of
    ``MORE_STARTS`` the best complete trial of each study it names (here the rigid
    study's, found independently from its trial table); the rigid study only its start."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    t = pd.read_csv(RIGID / "trials.csv")
    best = t[t["state"] == "COMPLETE"].sort_values("loss").iloc[0]
    start = band_fit.start_values("rigid")
    assert band_fit.first_trials("rigid", "summed") == [start]
    first = band_fit.first_trials("rigid_clip_avoid_collision", "summed")
    assert first == [start, {p: float(best[p]) for p in bf.PARAMS}]
    assert start["max_speed"] == pytest.approx(0.44547, abs=1e-5)   # the rigid twin's


def test_more_starts_names_the_trial_each_start_came_from(tmp_path, monkeypatch):
    """Trial 1 of a study with one more start is found in the other study's table by its
    eight values (to 1e-12: csv text parsed twice); a trial 1 that is none of its trials
    is refused."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    monkeypatch.setattr(band_fit, "study_dir", lambda reading, loss: tmp_path / reading)
    (tmp_path / "rigid").mkdir()
    other = pd.DataFrame({"number": [6, 7], **{p: [0.5, 0.25] for p in bf.PARAMS}})
    other.to_csv(tmp_path / "rigid" / "trials.csv", index=False)
    mine = pd.DataFrame({"number": [0, 1], **{p: [0.9, 0.25 * (1 + 1e-15)]
                                              for p in bf.PARAMS}})
    assert band_fit.more_starts("rigid_clip_avoid_collision", mine) == [("rigid", 7)]
    assert band_fit.more_starts("rigid", mine) == []
    mine.loc[1, "gain"] = 0.3
    with pytest.raises(ValueError, match="trial 1 is no trial of the rigid study"):
        band_fit.more_starts("rigid_clip_avoid_collision", mine)


def test_the_rigid_cost_lines_name_each_study_and_their_total():
    """``rigid_markdown`` with two rigid studies (made-up tables): each its own line with
    its reading, starts and lost trials (one not in its table: left RUNNING), each its
    CPU against the 8 CPU-hours, then both together:
    3 600 + 7 200 s = 3.00 CPU-hours, 38 % of 8, 5.00 short."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    def trials(n):
        return pd.DataFrame({"number": range(n), "state": ["COMPLETE", "PRUNED"] * (n // 2),
                             "loss": [10.0 - i for i in range(n)], "cpu_s": [5.0] * n})

    cost = {"runs": 60, "scenario": "paper/calibrated_rigid", "seed": 101, "cpu_s": 2.0,
            "cpu_per_run_s": 0.03, "paths": {"small": 60}, "fit_seeds": 3,
            "complete_trial_cpu_s": 60}
    rigid = {"rigid": {"trials": trials(10), "sessions": [
                 {"cpu_s": 3600.0, "wall_s": 600.0}], "more_starts": []},
             "rigid_clip_avoid_collision": {"trials": trials(20), "sessions": [
                 {"cpu_s": 7200.0, "wall_s": 1200.0, "trials_total": 21}],   # 1 left RUNNING
                 "more_starts": [("rigid", 251)]}}
    text = band_fit.rigid_markdown(cost, {"default": {"trials": trials(4)}}, None, rigid)
    lines = text.splitlines()
    clip = next(x for x in lines if "the rigid study `rigid_clip_avoid_collision`" in x)
    assert "`--set robots.clip=avoid_collision`" in clip
    assert "trial 1 the best complete trial of the `rigid` study (trial 251)" in clip
    assert "**21 trials** (10 complete, 10 pruned, 1 lost to a killed worker)" in clip
    assert "20.0 min of wall and 2.00 CPU-hours" in clip
    assert "this study has had 2.00 of them (25%)" in text
    assert lines[-1] == ("- the 2 rigid studies together: **3.00 CPU-hours** of the issue's 8 "
                         "(38%), 5.00 short of it.")


def test_target_checks_use_each_models_targets():
    """mae 1.1 meets the kinematic ≤ 1.2, not rigid's ≤ 1.0; a 12 % steps error meets
    rigid's ≤ 15 %, not the kinematic ≤ 10 %; an undecided claim is no target."""
    m = {"arrival_cells": {"mean": 50.0, "max": 70}, "mae": 1.1, "table_1_mean": 4.0,
         "rho": -0.9, "rho_cells": 20, "steps_err": 0.12,
         "claim_5": {"with_arrival": 0, "runs": 1000},
         "claims": {1: (4, 5, True), 2: (3, 5, True), 7: (0, 1, False)}}
    kin = {name: ok for name, ok, _ in bf.target_checks(m, "kinematic")}
    rigid = {name: ok for name, ok, _ in bf.target_checks(m, "rigid")}
    assert (kin["mae"], kin["steps error"]) == (True, False)
    assert (rigid["mae"], rigid["steps error"]) == (False, True)
    assert sum(kin.values()) == sum(rigid.values()) == 6    # 6 measures − 1, + claim 1
    assert "claim 7" not in kin and kin["claim 2"] is False
    text = bf.verdict_markdown({"fit R": m}, "rigid")
    assert "mae 1.10 against ≤ 1.0 (+0.10)" in text.split("Missed")[1]
    assert "steps error 12.0% against ≤ 15 %" in text.split("Missed")[0]


def test_the_answer_table_judges_each_column_by_its_own_models_targets():
    """Both models in one table, without the held-out blocks: the same measures (mae 1.1,
    steps error 12 %) meet the kinematic mae and the rigid steps target only; the target
    column names both models' thresholds; the last row counts each column's targets met
    (8 here: 6 measures and the 2 claims a seed decides)."""
    m = {"arrival_cells": {"mean": 50.0, "max": 70}, "mae": 1.1, "table_1_mean": 4.0,
         "rho": -0.9, "rho_cells": 20, "steps_err": 0.12,
         "claim_5": {"with_arrival": 0, "runs": 1000}, "ll": -10.0, "ll_interval": (-12.0, -9.0),
         "claims": {1: (4, 5, True), 2: (3, 5, True), **{n: (0, 1, False) for n in range(3, 8)}}}
    md = bf.targets_markdown({"fit K": None, "fit R": None}, {"fit K": m, "fit R": m},
                             {"fit K": "kinematic", "fit R": "rigid"}, held=False)
    lines = md.splitlines()
    assert lines[0] == "| measure (paper) | target | kinematic: fit K | rigid: fit R |"
    rows = {c[0]: c[1:] for c in (line.strip("| ").split(" | ") for line in lines[2:])}
    assert all(len(c) == 3 for c in rows.values())
    assert rows["mean \\|arrivals − paper\\|, the 39 listed cells"] == [
        "≤ 1.2 kinematic / ≤ 1.0 rigid", "1.10 ✓", "1.10 ✗"]
    assert rows["median \\|steps − paper\\| / paper, listed cells"] == [
        "≤ 10 % kinematic / ≤ 15 % rigid", "12.0% ✗", "12.0% ✓"]
    assert rows["claim 2: seeds holding"][1:] == ["3/5 ✗", "3/5 ✗"]
    assert rows["claim 7: seeds holding"][1:] == ["not testable"] * 2
    assert rows["log-likelihood of the paper's table (95 % bootstrap)"][1] == \
        "-10.0 (-12.0 … -9.0)"
    assert rows["targets met (the 6 measures and each claim a seed decides)"][1:] == [
        "6 of 8", "6 of 8"]
    one = bf.targets_markdown({"fit R": None}, {"fit R": m}, "rigid", held=False)
    assert "| ≤ 1.0 | 1.10 ✗ |" in one and "| measure (paper) | target | fit R |" in one


def test_a_stop_file_ends_the_worker_after_its_trial(tmp_path):
    """The worker's callback: the trial that sees ``STOP`` appear finishes and is
    recorded COMPLETE, and no further trial starts."""
    import sys

    import optuna

    sys.path.insert(0, str(ROOT / "scripts"))
    from band_fit import STOP, stop_on_file

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = optuna.create_study()

    def objective(trial):
        if trial.number == 2:
            (tmp_path / STOP).write_text("")
        return trial.suggest_float("x", 0, 1)

    study.optimize(objective, n_trials=10, callbacks=[stop_on_file(tmp_path)])
    assert [t.state.name for t in study.trials] == ["COMPLETE"] * 3


def test_a_resumable_table_is_written_whole_and_read_back_without_lost_rows(tmp_path):
    """``write_table`` replaces the file in one step (no ``.tmp`` is left), and
    ``finished_rows`` drops a row whose loss is NaN, as a cut-off last line would read."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    from band_fit import finished_rows, write_table

    path = tmp_path / "bootstrap.csv"
    write_table([{"number": 1, "seed": 301, "loss": 10.5}], path)
    assert [p.name for p in tmp_path.iterdir()] == ["bootstrap.csv"]
    path.write_text(path.read_text() + "2,302,\n")
    assert finished_rows(path) == [{"number": 1, "seed": 301, "loss": 10.5}]
    assert finished_rows(tmp_path / "missing.csv") == []


def test_fit_refuses_a_worker_number_an_earlier_session_ran(tmp_path, monkeypatch, capsys):
    """A resumed study's workers need new numbers (their sampler seeds): the rigid study's
    sessions ran workers 0-3, so ``--first-worker 3`` and ``-1`` exit 2 before any worker
    starts, and the message names the first free number."""
    import json
    import sys

    import pytest

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    (tmp_path / "fit.json").write_text(json.dumps({"sessions": [
        {"jobs": 2}, {"jobs": 2, "first_worker": 2}]}))
    monkeypatch.setattr(band_fit, "study_dir", lambda reading, loss: tmp_path)
    monkeypatch.setattr(band_fit, "do_fit", lambda *a: pytest.fail("a worker started"))
    assert band_fit.used_workers(tmp_path) == {0, 1, 2, 3}
    for first in ("3", "-1"):
        with pytest.raises(SystemExit) as stop:
            band_fit.main(["fit", "rigid", "--jobs", "2", f"--first-worker={first}"])
        assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "worker(s) [3] already ran" in err and "--first-worker 4 or higher" in err
    assert "expected a worker number ≥ 0" in err
    assert band_fit.fit_refusal("rigid", "summed", 2, 4) is None


def test_bootstrap_without_a_trial_table_exits_2(tmp_path, monkeypatch, capsys):
    import sys

    import pytest

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    monkeypatch.setattr(band_fit, "study_dir", lambda reading, loss: tmp_path)
    monkeypatch.setattr(band_fit, "do_bootstrap", lambda *a: pytest.fail("it ran"))
    with pytest.raises(SystemExit) as stop:
        band_fit.main(["bootstrap"])
    assert stop.value.code == 2
    assert f"{tmp_path / 'trials.csv'}: no trial table" in capsys.readouterr().err


def test_reading_a_study_leaves_its_journal_as_it_was(tmp_path, monkeypatch):
    """``curve`` (and any reader) opens the study with ``read_study``: optuna's
    ``create_study(load_if_exists=True)``, which the workers use, appends a "create study"
    entry to the journal each time before it finds the study, so reading a finished study
    rewrote its asset. A journal with two trials: read twice, the same bytes."""
    import sys

    import optuna

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    monkeypatch.setattr(band_fit, "study_dir", lambda reading, loss: tmp_path)
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    study = band_fit.open_study("rigid", "summed")
    for x in (1.0, 2.0):
        study.add_trial(optuna.trial.create_trial(
            params={"x": x}, distributions={"x": optuna.distributions.FloatDistribution(0, 3)},
            value=x))
    before = (tmp_path / "study.journal").read_bytes()
    for _ in range(2):
        assert [t.value for t in band_fit.read_study("rigid", "summed").trials] == [1.0, 2.0]
    assert (tmp_path / "study.journal").read_bytes() == before
    band_fit.open_study("rigid", "summed")
    assert (tmp_path / "study.journal").read_bytes() != before   # what reading once did


ANSWER = {"start": ("kinematic", ASSETS / "default" / "fresh_start.csv.gz",
                    ASSETS / "default" / "lines_start.csv"),
          "default": ("kinematic", ASSETS / "summed" / "default" / "fresh_best.csv.gz",
                      ASSETS / "summed" / "default" / "lines_best.csv"),
          "clip": ("kinematic", ASSETS / "summed" / "clip_avoid_collision" / "fresh_best.csv.gz",
                   ASSETS / "summed" / "clip_avoid_collision" / "lines_best.csv"),
          "rigid_start": ("rigid", RIGID / "fresh_start.csv.gz", RIGID / "lines_start.csv"),
          "rigid": ("rigid", RIGID / "fresh_best.csv.gz", RIGID / "lines_best.csv"),
          "rigid_clip": ("rigid", CLIP / "fresh_best.csv.gz", CLIP / "lines_best.csv")}
"""The guide's answer's six candidates: model, fresh-seed runs on every known cell,
claim 7's line runs."""


@pytest.fixture(scope="module")
def answer():
    """Per candidate: its model, fresh-seed measures and :func:`.band_fits.target_checks`
    (name → (met, text))."""
    from swarmphys.experiments.reproduce.targets import fresh_measures

    out = {}
    for k, (model, runs, _) in ANSWER.items():
        m = fresh_measures(pd.read_csv(runs))
        out[k] = (model, m, {n: (ok, t) for n, ok, t in bf.target_checks(m, model)})
    return out


def _minus(x: float) -> str:
    return f"{x:.2f}".replace("-", "−")


def _pct(x: float) -> str:
    return f"{x * 100:.1f} %"


def _answer_text() -> str:
    text = GUIDE.read_text(encoding="utf-8")
    a = text.index("## The answer, on seeds no fit saw")
    return " ".join(text[a:text.index("## Contact models", a)].split())


@pytest.mark.slow
def test_the_answers_targets_sentences_are_the_assets(answer):
    """The list under the answer's table, bullets 1–4: the targets each candidate meets,
    those none meets, and by how much the nearest candidate misses each, rebuilt from
    the fresh-seed runs through ``target_checks`` (the table's own verdicts)."""
    m = {k: v[1] for k, v in answer.items()}
    ok = {k: {n: c[0] for n, c in v[2].items()} for k, v in answer.items()}
    say = {k: {n: c[1] for n, c in v[2].items()} for k, v in answer.items()}
    kin = [k for k, v in answer.items() if v[0] == "kinematic"]
    rig = [k for k, v in answer.items() if v[0] == "rigid"]
    met = {k: sum(v.values()) for k, v in ok.items()}
    assert {len(v) for v in ok.values()} == {12} and max(met.values()) == 6
    never = [n for n in ok["start"] if not any(v[n] for v in ok.values())]
    assert never == ["arrival cells", "claim 3"]
    fewest = min(m, key=lambda k: m[k]["arrival_cells"]["max"])
    lowest_mean = min(m, key=lambda k: m[k]["arrival_cells"]["mean"])
    claim_3 = {k: m[k]["claims"][3][0] for k in m}
    assert fewest == "rigid_start" and lowest_mean == "rigid_clip"
    assert max(claim_3[k] for k in rig) == claim_3["rigid_clip"] == 1
    # the kinematic twin: the steps targets met by both refits, Table 1 by none
    assert all(ok[k][n] for k in ("default", "clip") for n in ("ρ", "steps error"))
    assert [k for k in kin if ok[k]["mae"]] == ["clip"]
    assert not any(ok[k]["Table 1"] for k in kin)
    nearest = min(kin, key=lambda k: abs(m[k]["table_1_mean"] - TABLE_1_MEAN))
    assert nearest == "clip" and all(m[k]["claims"][2][0] == 0 for k in kin)
    # rigid bodies: the first twin meets mae, Table 1 and steps; both miss claims 3 and 5
    assert [n for n in ("mae", "Table 1", "steps error") if ok["rigid_start"][n]] == [
        "mae", "Table 1", "steps error"]
    assert all(m[k]["claims"][5][0] == 0 for k in rig)
    assert all(m[k]["claims"][3][0] == 0 for k in ("rigid_start", "rigid"))
    assert not math.isfinite(m["rigid_start"]["rho"]) and ok["rigid"]["ρ"]
    r, s, c = m["rigid_start"], m["rigid"], m["rigid_clip"]
    within_78 = sum(v <= 78 for v in r["arrival_cells"]["per_seed"].values())
    lls = {k: m[k]["ll"] for k in m}
    assert max(lls, key=lls.get) == "rigid_clip"
    from swarmphys.experiments.reproduce.targets import fresh_measures

    clip_start = sum(ok for _, ok, _ in bf.target_checks(
        fresh_measures(pd.read_csv(CLIP / "fresh_start.csv.gz")), "rigid"))
    words = [
        f"the best meet {max(met.values())} of 12",
        f"the first kinematic twin {met['start']}, the default refit {met['default']}, the "
        f"`clip: avoid_collision` refit {met['clip']}, the first rigid twin "
        f"{met['rigid_start']}, the rigid refit {met['rigid']}, the rigid "
        f"`clip: avoid_collision` refit {met['rigid_clip']}.",
        f"The fewest are the first rigid twin's: {say[fewest]['arrival cells']} ({within_78} "
        f"of its 5 draws within 78); the lowest mean is the rigid `clip: avoid_collision` "
        f"refit's, {c['arrival_cells']['mean']:.1f} (max {c['arrival_cells']['max']})",
        f"holds on at most {max(claim_3[k] for k in kin)} of 5 seeds in the kinematic twin "
        f"and on at most {claim_3['rigid_clip']} in rigid bodies (the `clip: avoid_collision` "
        "refit)",
        f"meet ρ ({_minus(m['default']['rho'])}, {_minus(m['clip']['rho'])}) and the steps "
        f"error ({_pct(m['default']['steps_err'])}, {_pct(m['clip']['steps_err'])}), the "
        f"clip refit also the mae ({m['clip']['mae']:.2f})",
        f"The nearest to Table 1 is the clip refit: {say[nearest]['Table 1']}.",
        f"meets the mae ({r['mae']:.2f}), Table 1 ({r['table_1_mean']:.2f}) and the steps "
        f"error ({_pct(r['steps_err'])}), but {r['claim_5']['with_arrival']} of "
        f"{r['claim_5']['runs']} runs arrive at w1 < 0.3 (the refit: "
        f"{s['claim_5']['with_arrival']})",
        f"its ρ is not reported ({r['rho_cells']} of 23 Table 2 cells arrive); the refit "
        f"meets ρ ({_minus(s['rho'])}) and the steps error ({_pct(s['steps_err'])}) and "
        f"loses Table 1 ({s['table_1_mean']:.2f})",
        f"keeps the steps error ({_pct(c['steps_err'])}) and has the highest log-likelihood "
        f"of the six ({c['ll']:.1f}), but misses ρ ({_minus(c['rho'])}), Table 1 "
        f"({c['table_1_mean']:.2f}) and the mae ({c['mae']:.2f}), and "
        f"{c['claim_5']['with_arrival']} of {c['claim_5']['runs']} runs arrive at w1 < 0.3: "
        f"{met['rigid_clip']} targets, against 7 for the reading's 20-trial short fit on the "
        f"grid and {clip_start} for its own trial 0".replace("(-", "(−"),
    ]
    text = _answer_text()
    for w in words:
        assert w in text, w


def _share(x: float) -> str:
    """A share in words, as the guide writes the rigid study's CPU against its budget."""
    return min(((abs(x - v), w) for v, w in ((0.25, "a quarter"), (1 / 3, "a third"),
                                             (0.5, "half"), (1.0, "all"))))[1]


@pytest.mark.slow
def test_the_answers_words_on_what_was_tried_are_the_assets(answer):
    """Bullets 5–8: the readings and fits tried (their assets' rows, trials and CPU), the
    reading that mattered most, claims 4 and 7 as far as the runs go, and the mechanism
    the sections show, with the guide's own sentences quoted."""
    from swarmphys.experiments.reproduce import ablations as ab
    from swarmphys.experiments.reproduce import readings_table as rt
    from swarmphys.experiments.reproduce.claims import MOVING, claim_3, claim_4, claim_5, claim_7
    from swarmphys.experiments.reproduce.scoring import score, steps_statistics

    grid = ROOT / "docs" / "assets" / "reproduction" / "readings"
    kin_grid, rigid_grid = grid / rt.FOLDERS["kinematic"], grid / rt.FOLDERS["rigid"]
    rows = {"kinematic": {n: rt.load(kin_grid, n, "start") for n in rt.readings()},
            "rigid": {n: rt.load(rigid_grid, n, "start") for n in rt.readings("rigid")}}
    assert all(df is not None for r in rows.values() for df in r.values())
    fits = {n: df for n in rt.readings() if (df := rt.load(kin_grid, n, "fit")) is not None}
    fit_trials = {len(pd.read_csv(kin_grid / n / "trials.csv")) for n in fits}
    assert len(fit_trials) == 1
    pairs = [n for n in rt.readings() if "+" in n]
    assert [n for n in rt.readings("rigid") if "+" in n] == pairs
    # the fits: trials and CPU from their own tables
    summed = {r: pd.read_csv(ASSETS / "summed" / r / "trials.csv")
              for r in ("default", "clip_avoid_collision")}
    cpu = {r: sum(x["cpu_s"] for x in json.loads(
        (ASSETS / "summed" / r / "fit.json").read_text())["sessions"]) for r in summed}
    assert len(summed["default"]) == len(summed["clip_avoid_collision"])
    per_cell = [len(pd.read_csv(ASSETS / r / "trials.csv"))
                for r in ("default", "clip_avoid_collision")]
    trials = pd.read_csv(RIGID / "trials.csv")
    states = trials["state"].value_counts()
    rigid_cpu = sum(x["cpu_s"] for x in json.loads((RIGID / "fit.json").read_text())["sessions"])
    clip = pd.read_csv(CLIP / "trials.csv")
    clip_sessions = json.loads((CLIP / "fit.json").read_text())["sessions"]
    clip_cpu = sum(x["cpu_s"] for x in clip_sessions)
    clip_total = max([len(clip), *(x["trials_total"] for x in clip_sessions)])
    clip_lost = clip_total - len(clip) + int((clip["state"] == "FAIL").sum())
    curve = pd.read_csv(RIGID / "convergence.csv")
    last_hour = curve[curve["cpu_s_so_far"] <= curve["cpu_s_so_far"].iloc[-1] - 3600]
    assert curve["best_so_far"].iloc[-1] < last_hour["best_so_far"].iloc[-1]   # not converged
    assert round(rigid_cpu / (8 * 3600) * 4) == 1                                # a quarter
    # the reading that mattered most: the one single reading with ρ ≤ −0.8, uncalibrated
    singles = {n: steps_statistics(df)["rho"] for n, df in rows["kinematic"].items()
               if "+" not in n}
    assert [n for n, rho in singles.items() if rho <= -0.8] == ["clip_avoid_collision"]
    kin = {k: v[1] for k, v in answer.items() if v[0] == "kinematic"}
    ok = {k: {n: c[0] for n, c in v[2].items()} for k, v in answer.items()}
    assert all(ok[k]["ρ"] and ok[k]["steps error"] for k in ("default", "clip"))
    assert min(kin, key=lambda k: kin[k]["mae"]) == "clip"
    rigid = {n: score(df, n_boot=1) for n, df in rows["rigid"].items()}
    rigid_clip_ll = rigid["clip_avoid_collision"]["ll"]
    assert max(rigid, key=lambda n: rigid[n]["ll"]) == "clip_avoid_collision"
    assert rigid["clip_avoid_collision"]["claim_5"]["with_arrival"] > 0
    assert not ok["clip"]["Table 1"]

    # no candidate and no readings row has Table 1 within 1.0 with claims 3 and 5 held
    def seeds_holding(df, claim):
        return sum(claim(df[df["seed"] == s]).holds is True for s in sorted(df["seed"].unique()))

    every = [*rows["kinematic"].values(), *fits.values(), *rows["rigid"].values()]
    assert not [df for df in every
                if abs(score(df, n_boot=1)["table_1_mean"] - TABLE_1_MEAN) <= 1.0
                and seeds_holding(df, claim_3) >= 4 and seeds_holding(df, claim_5) >= 4]
    assert not [k for k in answer if ok[k]["Table 1"] and ok[k]["claim 3"] and ok[k]["claim 5"]]

    # claim 4 on the readings' grid, whose Figure 8 curves reach w1 = 10
    assert rows["kinematic"]["default"][W1].max() == 10
    kin_rows = [*rows["kinematic"].values(), *fits.values()]
    held_4 = {"kinematic": sum(seeds_holding(df, claim_4) >= 4 for df in kin_rows),
              "rigid": sum(seeds_holding(df, claim_4) >= 4 for df in rows["rigid"].values())}
    assert all(answer[k][1]["claims"][4][0] >= 4 for k in answer)
    # claim 7 on its line runs
    lines = {k: pd.read_csv(v[2]) for k, v in ANSWER.items()}
    seven = {k: [claim_7(df[df["seed"] == s]).holds for s in bf.EVAL_SEEDS]
             for k, df in lines.items()}
    assert all(v is None for v in seven["default"])
    moving = [df[MOVING].mean() for df in lines.values()]
    wreck = [df["with_wreck"].mean() for df in lines.values()]
    # what would get there: the ablations of "What physics changes"
    abl = {a.name: ab.load(ROOT / "docs" / "assets" / "reproduction", a) for a in ab.ABLATIONS}
    slide_on, slide_off = (ab.stats(ab.cells_of(x, ab.ZERO_CELLS)) for x in abl["rigid_touch"])
    _, through_t1 = (ab.stats(ab.cells_of(x, ab.TABLE_1_CELLS)) for x in abl["kinematic_touch"])
    _, through_zeros = (ab.stats(ab.cells_of(x, ab.ZERO_CELLS)) for x in abl["kinematic_touch"])
    assert slide_off["with_arrival"] == 0
    words = [
        f"Uncalibrated, on a {len(rt.grid())}-cell grid × {len(rt.EVAL_SEEDS)} fresh seeds: "
        f"each reading of the issue's item 3 alone, then {len(pairs)} pairs, "
        f"{len(rows['kinematic'])} rows on the kinematic twin and {len(rows['rigid'])} on "
        f"rigid bodies; {len(fits)} short fits of {fit_trials.pop()} trials on the kinematic "
        "twin",
        f"2 kinematic readings × {len(summed['default'])} trials "
        f"({cpu['default'] / 60:.1f} and {cpu['clip_avoid_collision'] / 60:.1f} CPU-minutes), "
        f"after {per_cell[0]} and {per_cell[1]} trials",
        f"on rigid bodies {len(trials)} trials ({states['COMPLETE']} complete, "
        f"{states['PRUNED']} pruned, {states['FAIL']} lost) in {rigid_cpu / 3600:.2f} "
        f"CPU-hours, {_share(rigid_cpu / 3600 / 8)} of the issue's 8, not converged, and "
        f"under `clip: avoid_collision` {clip_total} trials "
        f"({(clip['state'] == 'COMPLETE').sum()} complete, "
        f"{(clip['state'] == 'PRUNED').sum()} pruned, {clip_lost} lost) in "
        f"{clip_cpu / 3600:.2f} CPU-hours: {(rigid_cpu + clip_cpu) / 3600:.2f} of "
        "the 8 CPU-hours in all",
        f"(ρ {_minus(singles['clip_avoid_collision'])} on the kinematic twin); refit, it has "
        f"the lowest kinematic mae ({kin['clip']['mae']:.2f}) and the nearest Table 1 "
        f"({kin['clip']['table_1_mean']:.2f}); on rigid bodies it has the highest "
        f"log-likelihood of the {len(rows['rigid'])} rows ({rigid_clip_ll:.0f})".replace(
            "(-", "(−"),
        f"it holds on at least 4 of 5 seeds in {held_4['kinematic']} of the {len(kin_rows)} "
        f"kinematic rows and in {'none' if held_4['rigid'] == 0 else held_4['rigid']} of the "
        f"{len(rows['rigid'])} rigid ones",
        f"it holds on at most {max(sum(v is True for v in s) for s in seven.values())} of 5 "
        f"seeds in any candidate (in the default refit no seed decides it), with "
        f"{min(moving):.2f}–{max(moving):.2f} contacts between two moving robots a run against "
        f"{min(wreck):.2f}–{max(wreck):.2f} with a wreck",
        f"({slide_on['mean']:.2f} robots a cell below the ratio rule; none once touches crash)",
        f"Table 1 rises to {through_t1['mean']:.2f} robots, but {through_zeros['mean']:.2f} "
        "arrive below the ratio rule",
        f"refits that keep the steps have {kin['default']['arrival_cells']['mean']:.1f} and "
        f"{kin['clip']['arrival_cells']['mean']:.1f} arrival cells a draw (paper 39)",
    ]
    text = _answer_text()
    for w in words:
        assert w in text, w
    # the quotes are the guide's own sentences, elsewhere on the page
    page = " ".join(GUIDE.read_text(encoding="utf-8").split()).lower()
    for quote in ("the same slide is what breaks claims 3 and 5",
                  "a survived touch lets the robot drive *through* the obstacle",
                  "breaks the paper's steps ∝ 1/w2", "the paper counts collisions as failure",
                  "they do not follow from eq. (4) with crash-on-touch"):
        assert page.count(quote) >= (2 if quote in text.lower() else 1), quote


def test_the_readings_table_names_the_full_studies_of_its_best_rows():
    """A rigid row's full calibration is the ``rigid_<row>`` study, a kinematic row's the
    study of its own name; a row without one (a pair) has none."""
    from swarmphys.experiments.reproduce import readings_table as rt

    best = ["clip_avoid_collision", "clip_avoid_collision+side_obstacles"]
    assert rt.full_studies("rigid", best) == ["rigid_clip_avoid_collision"]
    assert rt.full_studies("kinematic", best) == ["clip_avoid_collision"]
    assert rt.full_studies("rigid", ["side_obstacles"]) == []


def test_a_studys_runs_are_on_its_own_scenario(monkeypatch):
    """``run_cells`` without a scenario runs the reading's own: the rigid studies'
    ``paper/calibrated_rigid`` with their ``--set`` texts, a kinematic reading's
    ``paper/calibrated_kinematic`` (the bootstrap and the profile call it so)."""
    import sys

    import swarmphys

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    calls = []

    def run_batch(scenario, seeds, overrides):
        calls.append((scenario, overrides[0]))
        return [{"step_path": "general"} for _ in overrides]

    monkeypatch.setattr(swarmphys, "run_batch", run_batch)
    monkeypatch.setattr("swarmphys.output.report.flat_metrics", lambda r: {})
    cells = bf.fit_cells()[0][:3]
    values = band_fit.start_values("default")
    for reading in ("rigid_clip_avoid_collision", "default"):
        runs, general = band_fit.run_cells(values, reading, cells, [301])
        assert len(runs) == 3 and general == 3
    (rigid, rigid_ov), (kin, kin_ov) = calls
    assert (rigid, kin) == ("paper/calibrated_rigid", "paper/calibrated_kinematic")
    assert "robots.clip=avoid_collision" in rigid_ov
    assert "robots.clip=avoid_collision" not in kin_ov
