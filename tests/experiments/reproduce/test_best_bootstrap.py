"""Issue 21's bootstrap of a fit's best values: the arithmetic on hand-made loss tables,
the assets are what the design says (top trials, fresh fit-side seeds, the fit cells),
and the guide's table is rebuilt from them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from swarmphys.experiments.reproduce import band_fits as bf
from swarmphys.experiments.reproduce import best_bootstrap as bb

ROOT = Path(__file__).resolve().parents[3]
ASSETS = ROOT / "docs" / "assets" / "reproduction" / "band_fit"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"
BOOTED = [r for r in [*bf.READINGS, *bf.RIGID_FITS]
          if (ASSETS / "summed" / r / bb.FILE).is_file()]


def _table(losses: list[list[float]], numbers: list[int]) -> pd.DataFrame:
    """A long loss table: trial ``numbers[i]`` (rank i + 1) at seeds 1, 2, …"""
    return pd.DataFrame([{"rank": i + 1, "number": n, "seed": s + 1, "loss": x}
                         for i, (n, row) in enumerate(zip(numbers, losses))
                         for s, x in enumerate(row)])


# three trials × two seeds; per resample the mean over its two drawn seeds:
#   seeds (1, 1): 1, 3, 4 → the first;  (2, 2): 5, 2, 4 → the second;
#   (1, 2) or (2, 1): 3, 2.5, 4 → the second
LOSSES = [[1.0, 5.0], [3.0, 2.0], [4.0, 4.0]]


def test_the_best_trial_of_each_resample_by_hand():
    _, _, m = bb.loss_matrix(_table(LOSSES, [7, 3, 12]))
    idx = np.array([[0, 0], [1, 1], [0, 1], [1, 0]])
    assert bb.best_per_resample(m, idx).tolist() == [0, 1, 1, 1]


def test_a_tie_goes_to_the_better_ranked_trial():
    _, _, m = bb.loss_matrix(_table([[1.0, 3.0], [2.0, 2.0]], [5, 1]))
    assert bb.best_per_resample(m, np.array([[0, 1]])).tolist() == [0]


def test_the_loss_matrix_is_in_rank_order_and_refuses_gaps_and_repeats():
    trials, seeds, m = bb.loss_matrix(_table(LOSSES, [7, 3, 12]))
    assert trials == [7, 3, 12] and seeds == [1, 2] and m.tolist() == LOSSES
    t = _table(LOSSES, [7, 3, 12])
    with pytest.raises(ValueError, match="misses"):
        bb.loss_matrix(t.iloc[1:])
    with pytest.raises(ValueError, match="twice"):
        bb.loss_matrix(pd.concat([t, t.iloc[:1]]))


def test_summary_shares_and_spread_by_hand():
    """Trial 7 is best only when both draws are seed 1: a quarter of resamples (±4 σ of
    2 000 draws, σ = 0.0097); so the value x (10, 20, 30) has median 20 and 95 % range
    10 … 20; on both seeds the means are 3, 2.5, 4, so trial 3 is best on all."""
    values = pd.DataFrame({"number": [3, 7, 12], "x": [20.0, 10.0, 30.0]})
    s = bb.summary(_table(LOSSES, [7, 3, 12]), values, ["x"], resamples=2000)
    assert s["trials"] == [7, 3, 12] and s["share"][2] == 0.0
    assert s["stays_best"] == pytest.approx(0.25, abs=0.04)
    assert s["share"][1] == pytest.approx(0.75, abs=0.04)
    assert s["values"]["x"] == {"fit_best": 10.0, "median": 20.0, "lo": 10.0, "hi": 20.0,
                                "top_lo": 10.0, "top_hi": 30.0}
    assert s["best_on_all"] == 3 and s["mean_loss"] == [3.0, 2.5, 4.0]


def test_the_seeds_are_fresh_and_fit_side():
    assert not set(bb.SEEDS) & {*bf.FIT_SEEDS, *bf.EVAL_SEEDS, *range(1, 14)}
    assert len(bb.SEEDS) >= 5 and 10 <= bb.TOP <= 20


@pytest.mark.parametrize("reading", BOOTED)
def test_the_loss_tables_are_the_top_trials_on_the_fit_cells(reading):
    folder = ASSETS / "summed" / reading
    table = pd.read_csv(folder / bb.FILE)
    trials = pd.read_csv(folder / "trials.csv")
    top = trials[trials["state"] == "COMPLETE"].sort_values("loss").head(bb.TOP)
    assert sorted(table["number"].unique()) == sorted(top["number"])
    assert set(table["seed"]) <= set(bb.SEEDS)
    # the kinematic twin on the compiled path; rigid contacts have none: every run general
    general = 0 if bf.model_of(reading) == "kinematic" else len(bf.fit_cells()[0])
    assert (table["general_runs"] == general).all()
    bb.loss_matrix(table)   # every trial at every seed run, once
    # each row's fit loss is its trial's, and rank 1 is the study's best
    fit_loss = dict(zip(trials["number"], trials["loss"]))
    assert (table["fit_loss"] == table["number"].map(fit_loss)).all()
    assert table.loc[table["rank"] == 1, "number"].unique().tolist() == [top.iloc[0]["number"]]


def test_the_guides_bootstrap_table_is_the_assets():
    if not BOOTED:
        pytest.skip("no bootstrap loss table in the assets")
    body = bb.assets_markdown(ASSETS)
    assert f"<!-- band:bootstrap -->\n\n{body}\n<!-- /band:bootstrap -->" in \
        GUIDE.read_text(encoding="utf-8")


def _fake_study(folder: Path) -> None:
    """A trial table of 3 complete trials (numbers 4, 2, 9 by loss) and a pruned one."""
    folder.mkdir()
    rows = [(4, "COMPLETE", 10.0), (2, "COMPLETE", 11.0), (9, "COMPLETE", 12.0),
            (5, "PRUNED", 1.0)]
    pd.DataFrame([{"number": n, "state": st, "loss": x, **{p: 0.001 * n for p in bf.PARAMS}}
                  for n, st, x in rows]).to_csv(folder / "trials.csv", index=False)


def test_the_bootstrap_runs_each_trial_and_seed_once_in_one_process_or_two(tmp_path,
                                                                            monkeypatch):
    """``band_fit.py bootstrap --jobs 2`` writes the same rows as one process (the
    order aside), each (trial, seed) of the top complete trials once, the rigid study's
    runs on its own scenario; a second run resumes and adds nothing. The runs are a
    stand-in whose loss is worked out by hand: gain × 1000 + seed / 1000."""
    import sys

    sys.path.insert(0, str(ROOT / "scripts"))
    import band_fit

    from swarmphys.experiments.reproduce import fit

    seen = tmp_path / "seen"
    seen.mkdir()

    def run_cells(values, reading, cells, seeds, scenario=None):
        (seen / f"{reading}-{seeds[0]}-{values['gain']}").write_text(
            scenario or bf.scenario_of(reading))
        return [[{"x": values["gain"] * 1000 + seeds[0] / 1000}] for _ in cells], len(cells)

    def measures(cells, runs, weights):
        return {"x": runs[0][0]["x"], "nll_sum": 1.0, "steps_nll": 0.0, "rho_nll": 0.0,
                "claims_nll": 0.0, "mae": 0.5, "rho": -0.9}

    monkeypatch.setattr(band_fit, "run_cells", run_cells)
    monkeypatch.setattr(fit, "measures", measures)
    monkeypatch.setattr(fit, "loss", lambda m, w: m["x"])
    tables = {}
    for jobs in (1, 2):
        root = tmp_path / f"jobs{jobs}"
        root.mkdir()
        _fake_study(root / "study")
        monkeypatch.setattr(band_fit, "study_dir", lambda r, loss, root=root: root / "study")
        band_fit.main(["bootstrap", "rigid_clip_avoid_collision", "--jobs", str(jobs)])
        band_fit.do_bootstrap(["rigid_clip_avoid_collision"], jobs=jobs)   # resumed: no rows
        t = pd.read_csv(root / "study" / bb.FILE)
        tables[jobs] = t.drop(columns="cpu_s").sort_values(["number", "seed"]).reset_index(
            drop=True)
    assert tables[1].equals(tables[2])
    t = tables[1]
    assert len(t) == 3 * len(bb.SEEDS) and not t.duplicated(["number", "seed"]).any()
    assert sorted(t["number"].unique()) == [2, 4, 9]          # the pruned trial 5 is not run
    assert dict(zip(t["number"], t["rank"])) == {4: 1, 2: 2, 9: 3}
    row = t[(t["number"] == 9) & (t["seed"] == bb.SEEDS[0])].iloc[0]
    assert row["loss"] == pytest.approx(9.0 + bb.SEEDS[0] / 1000)
    assert row["fit_loss"] == 12.0 and row["general_runs"] == len(bf.fit_cells()[0])
    assert {p.read_text() for p in seen.iterdir()} == {"paper/calibrated_rigid"}
