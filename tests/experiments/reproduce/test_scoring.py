"""The scoring rule (:mod:`swarmphys.experiments.reproduce.scoring`) against values
worked out by hand on a 3-cell, 3-seed example, and the statistics beside it."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest

from swarmphys.experiments.reproduce import scoring
from swarmphys.experiments.reproduce.paper import TABLE_2, W1, W2
from swarmphys.experiments.reproduce.scoring import ALPHA

# A = (0.5, 0.1): listed, the paper has 5; B = (0.6, 0.2): listed, 6; C = (0.5, 0.5): a
# known zero (Table 1's region). Arrivals per seed 1, 2, 3. (5, 1) is a cell the paper
# does not know: it must not count anywhere.
CELLS = {(0.5, 0.1): [5, 5, 2], (0.6, 0.2): [0, 1, 2], (0.5, 0.5): [0, 0, 1],
         (5.0, 1.0): [9, 9, 9]}


def _df(cells=CELLS, steps=4000) -> pd.DataFrame:
    return pd.DataFrame([{W1: w1, W2: w2, "seed": s + 1, "arrived": a,
                          "last_arrival_step": steps if a else None, "robot_robot_episodes": 0,
                          "status": "ok"}
                         for (w1, w2), per in cells.items() for s, a in enumerate(per)])


def test_alpha_is_one_seed_in_all():
    assert ALPHA == 0.1 and scoring.COUNTS * ALPHA == pytest.approx(1.0)


def test_log_likelihood_by_hand():
    # p_c(k) = (n_c(k) + 0.1) / (3 + 1): A p(5) = 2.1/4, B p(6) = 0.1/4, C p(0) = 2.1/4
    s = scoring.score(_df(), n_boot=200)
    hand = 2 * math.log(2.1 / 4) + math.log(0.1 / 4)
    assert s["cells"] == 3 and s["listed"] == 2 and s["seeds"] == [1, 2, 3]
    assert s["ll"] == pytest.approx(hand) and s["ll"] == pytest.approx(-4.97759, abs=1e-5)
    assert s["ll_per_cell"] == pytest.approx(hand / 3)


def test_weighted_seeds_by_hand():
    cells, x, _ = scoring.arrival_matrix(_df())
    y = cells["paper"].to_numpy(float)
    # seed 1 three times: A 5 → (3 + .1)/4, B 0 ≠ 6 → .1/4, C 0 → 3.1/4
    w = np.array([[3, 0, 0], [0, 1, 2]])
    # seeds 2, 3, 3: A {5, 2, 2} → 1.1/4; B {1, 2, 2} → .1/4; C {0, 1, 1} → 1.1/4
    got = scoring.log_likelihood(x, y, w)
    assert got[0] == pytest.approx(2 * math.log(3.1 / 4) + math.log(0.1 / 4))
    assert got[1] == pytest.approx(2 * math.log(1.1 / 4) + math.log(0.1 / 4))


def test_bootstrap_resamples_seeds_shared_by_all_cells():
    """The 27 ordered resamples of 3 seeds, enumerated: each interval end is an atom of
    probability ≥ 1/27 at the distribution's ends, so the percentile ends are exactly
    the smallest and largest resample scores. Resampling each cell's seeds on its own
    would reach lower (A and C at their worst in one draw is not a seed resample)."""
    cells, x, _ = scoring.arrival_matrix(_df())
    y = cells["paper"].to_numpy(float)
    exact = []
    for draw in itertools.product(range(3), repeat=3):
        w = np.bincount(draw, minlength=3)[None, :]
        exact.append(float(scoring.log_likelihood(x, y, w)[0]))
    lo, hi = scoring.bootstrap(x, y, n=2000, seed=0)
    assert lo == pytest.approx(min(exact)) and hi == pytest.approx(max(exact))
    # the worst resample is seed 3 three times: A 2 ≠ 5, B 2 ≠ 6, C 1 ≠ 0
    assert min(exact) == pytest.approx(3 * math.log(0.1 / 4))
    # the best: seed 1 or 2 three times (A 5, C 0 each time)
    assert max(exact) == pytest.approx(2 * math.log(3.1 / 4) + math.log(0.1 / 4))


def test_ceiling_by_hand():
    c = scoring.score(_df(), n_boot=100)["ceiling"]
    a, b = math.log(1.1 / 3), math.log(0.1 / 3)
    # seed 1 held out (others [5,2], [1,2], [0,1]): own 5, 0, 0 → a, b, a; paper 5, 6, 0
    # seed 2 held out (others [5,2], [0,2], [0,1]): own 5, 1, 0 → a, b, a; paper the same
    # seed 3 held out (others [5,5], [0,1], [0,0]): own 2, 2, 1 → b, b, b;
    #   paper 5, 6, 0 → 2.1/3, b, 2.1/3
    assert c["own"] == pytest.approx([2 * a + b, 2 * a + b, 3 * b])
    assert c["paper"] == pytest.approx([2 * a + b, 2 * a + b, 2 * math.log(2.1 / 3) + b])
    assert c["own_mean"] == pytest.approx(np.mean(c["own"]))


def test_arrival_cells_per_draw():
    ac = scoring.score(_df(), n_boot=10)["arrival_cells"]
    # seed 1: A only; seed 2: A, B; seed 3: A, B, C ((5, 1) is not known)
    assert ac["per_seed"] == {1: 1, 2: 2, 3: 3}
    assert (ac["mean"], ac["min"], ac["max"], ac["paper"]) == (2.0, 1, 3, 39)


def test_the_papers_own_rho_is_minus_0_97():
    s = scoring.steps_statistics(_df())
    assert s["paper_rho"] == pytest.approx(-0.9719, abs=1e-4)
    assert scoring.PAPER_RHO == round(s["paper_rho"], 2)


def _table_2(arriving: int, factor: float = 1.1) -> pd.DataFrame:
    rows = []
    for i, r in enumerate(TABLE_2):
        for seed in (1, 2):
            hit = i < arriving
            rows.append({W1: r.w1, W2: r.w2, "seed": seed, "arrived": 1 if hit else 0,
                         "last_arrival_step": r.steps * factor if hit else None,
                         "robot_robot_episodes": 0, "status": "ok"})
    return pd.DataFrame(rows)


def test_rho_over_table_2_needs_18_cells_with_arrivals():
    s = scoring.steps_statistics(_table_2(18))
    first = TABLE_2[:18]
    # steps × 1.1 keeps the ranks: ρ is the paper's own over those 18 cells
    from scipy.stats import spearmanr

    assert s["rho"] == pytest.approx(spearmanr([r.w2 for r in first],
                                               [r.steps for r in first]).statistic)
    assert s["rho_cells"] == 18 and s["rho_ran"] == 23
    assert s["steps_err"] == pytest.approx(0.1) and s["steps_err_table2"] == pytest.approx(0.1)
    few = scoring.steps_statistics(_table_2(17))
    assert math.isnan(few["rho"]) and few["rho_cells"] == 17
    text = scoring.score_text(scoring.score(_table_2(17), n_boot=10))
    assert "not reported (arrivals in 17 of 23 cells" in text


def test_per_cell_steps_error_uses_the_median_over_seeds():
    r = TABLE_2[0]
    df = pd.DataFrame([{W1: r.w1, W2: r.w2, "seed": s, "arrived": 1, "last_arrival_step": st,
                        "robot_robot_episodes": 0, "status": "ok"}
                       for s, st in ((1, 200), (2, 250), (3, 300))])
    cell = next(c for c in scoring.steps_statistics(df)["per_cell"] if c["ran"])
    assert cell["steps_median"] == 250 and cell["error"] == pytest.approx(abs(250 - 225) / 225)


def test_table_1_mean_and_claim_5_runs():
    s = scoring.score(_df({(0.5, 0.1): [5, 5, 2], (0.6, 0.2): [0, 1, 2],
                           (0.2, 0.5): [0, 3, 0]}), n_boot=10)
    assert s["table_1_mean"] == pytest.approx((4 + 1) / 2)
    assert s["claim_5"] == {"runs": 3, "with_arrival": 1}


def test_the_text_names_every_statistic():
    text = scoring.score_text(scoring.score(_df(), n_boot=50))
    for part in ("log-likelihood of the paper's table: -5.0", "α = 0.1", "ceiling",
                 "arrival cells in one draw: mean 2.0, min 1, max 3 over seeds (paper 39)",
                 "ρ(w2, steps)", "Table 1 mean arrivals", "mae", "recall", "precision"):
        assert part in text


def test_ceiling_recall_precision_by_hand():
    # (was scripts/grid_targets.py) A arrives on every seed, B on seed 1 only, C never
    df = _df({(0.5, 0.1): [2, 1, 3], (0.5, 0.5): [1, 0, 0], (0.4, 0.5): [0, 0, 0],
              (5.0, 1.0): [4, 4, 4]})
    c = scoring.ceiling_recall_precision(df)
    # seed 1 as the paper: {A, B} listed, the others' mean ≥ 0.5 gives {A}: recall 1/2,
    # precision 1. Seeds 2 and 3: {A} listed, {A, B} ours (B's mean is 0.5): 1 and 1/2.
    assert c["cells"] == 3 and c["listed_per_draw"] == [2, 1, 1]
    assert c["recall_each"] == [0.5, 1.0, 1.0] and c["precision_each"] == [1.0, 0.5, 0.5]


def test_seed_selection_refuses_absent_seeds():
    df = _df()
    assert sorted(scoring.select_seeds(df, [1, 3])["seed"].unique()) == [1, 3]
    from swarmphys.errors import UsageError

    with pytest.raises(UsageError, match="no run of seed.s. 4, 5"):
        scoring.select_seeds(df, [3, 4, 5], "r.csv")
