"""The seven claim checks on synthetic results that satisfy and that violate each."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from swarmphys.experiments.reproduce import claims
from swarmphys.experiments.reproduce.paper import W1, W2

W1S = (0.1, 0.2, 0.3, 0.6, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0)
W2S = (0.1, 0.2, 0.3, 1.0, 1.5, 2.0, 2.5, 3.0)


def frame(fn, seeds=(1,), w1s=W1S, w2s=W2S) -> pd.DataFrame:
    """One row per (w1, w2, seed) with the columns ``fn(w1, w2, seed)`` returns."""
    rows = []
    for a, b, s in itertools.product(w1s, w2s, seeds):
        r = {"arrived": 0, "last_arrival_step": None, "robot_robot_episodes": 0}
        r.update(fn(a, b, s))
        if r["arrived"] == 0:
            r["last_arrival_step"] = None
        rows.append({W1: a, W2: b, "seed": s, **r})
    return pd.DataFrame(rows)


def paper_like(a, b, s):
    """Arrivals and steps shaped like the paper's findings."""
    ok = a >= 0.3 and a >= 2.5 * b and b <= 2.7
    arrived = min(7, int(2 + 3 * a)) if ok else 0
    steps = 500 / b * (1 + (0.3 * np.sin(7 * a) if b <= 0.3 else 0.02 * np.sin(a)))
    return {"arrived": arrived, "last_arrival_step": steps,
            "robot_robot_episodes": int(a + 2 * b) + s % 2}


def test_paper_like_data_satisfies_every_claim_on_every_seed():
    df = frame(paper_like, seeds=(1, 2))
    verdicts = claims.check_claims(df)
    assert [v.number for v in verdicts] == list(range(1, 8))
    for v in verdicts:
        assert v.overall.holds is True, (v.number, v.overall.detail)
        assert v.seeds == [1, 2] and v.seeds_holding == 2


def test_claim_1_steps_fall_with_w2():
    assert claims.claim_1(frame(lambda a, b, s: {"arrived": 1, "last_arrival_step": 500 / b}))\
        .holds is True
    flat = claims.claim_1(frame(lambda a, b, s: {"arrived": 1,
                                                 "last_arrival_step": 300 + 10 * b}))
    assert flat.holds is False and flat.value == pytest.approx(1.0)


def test_claim_2_arrivals_fall_and_stop_above_2_7():
    good = claims.claim_2(frame(lambda a, b, s: {"arrived": max(0, round(6 - 2 * b))}))
    assert good.holds is True and good.value == 2.5
    rising = claims.claim_2(frame(lambda a, b, s: {"arrived": int(2 * b)}))
    assert rising.holds is False
    late = claims.claim_2(frame(lambda a, b, s: {"arrived": 5 if b < 1 else (1 if b == 3 else 0)}))
    assert late.holds is False and late.value == 3.0
    short = claims.claim_2(frame(lambda a, b, s: {"arrived": 1}, w2s=(0.1, 1.0, 2.0)))
    assert short.holds is None


def test_claim_3_ratio_threshold():
    ok = claims.claim_3(frame(lambda a, b, s: {"arrived": 2 if a >= 2.5 * b else 0}))
    assert ok.holds is True and ok.value == 0.0
    everywhere = claims.claim_3(frame(lambda a, b, s: {"arrived": 2}))
    below = sum(a < 2 * b for a in W1S for b in W2S) / (len(W1S) * len(W2S))
    assert everywhere.holds is False and everywhere.value == pytest.approx(below)
    assert claims.claim_3(frame(lambda a, b, s: {"arrived": 0})).holds is None


def test_claim_4_rise_to_a_plateau():
    plateau = claims.claim_4(frame(lambda a, b, s: {"arrived": min(7, int(3 * a))}))
    assert plateau.holds is True and plateau.value == 1.0
    falling = claims.claim_4(frame(lambda a, b, s: {"arrived": max(0, int(8 - a))}))
    assert falling.holds is False and falling.value == 0.0
    peak_then_drop = claims.claim_4(frame(lambda a, b, s: {"arrived": 7 if a == 1.0 else 1}))
    assert peak_then_drop.holds is False


def test_claim_5_no_arrival_below_w1_0_3():
    assert claims.claim_5(frame(lambda a, b, s: {"arrived": 0 if a < 0.3 else 3})).holds is True
    bad = claims.claim_5(frame(lambda a, b, s: {"arrived": 2}))
    assert bad.holds is False and bad.value == 2.0
    assert claims.claim_5(frame(lambda a, b, s: {"arrived": 2}, w1s=(1.0, 2.0))).holds is None


def test_claim_6_steps_weakly_depend_on_w1():
    weak = claims.claim_6(frame(paper_like))
    assert weak.holds is True and weak.value < 0.05
    strong = claims.claim_6(frame(lambda a, b, s: {"arrived": 1, "last_arrival_step": 100 * a}))
    assert strong.holds is False and strong.value > 1.0


def test_claim_7_robot_collisions_grow_with_both_weights():
    grow = claims.claim_7(frame(lambda a, b, s: {"robot_robot_episodes": int(a + 3 * b)}))
    assert grow.holds is True
    only_w1 = claims.claim_7(frame(lambda a, b, s: {"robot_robot_episodes": int(2 * a)}))
    assert only_w1.holds is False and only_w1.value == pytest.approx(0.0, abs=1e-9)
    none = claims.claim_7(frame(lambda a, b, s: {"robot_robot_episodes": 0}))
    assert none.holds is None


def test_spread_over_seeds_counts_each_seed():
    """Seed 1 satisfies claim 5, seed 2 violates it: 1 of 2 seeds, overall not."""
    df = frame(lambda a, b, s: {"arrived": 1 if (s == 2 or a >= 0.3) else 0}, seeds=(1, 2))
    v = {x.number: x for x in claims.check_claims(df)}[5]
    assert v.overall.holds is False
    assert [o.holds for o in v.per_seed] == [True, False]
    assert v.seeds_holding == 1
    mean, sd = v.spread
    per_seed_means = [0.0, 1.0]
    assert mean == pytest.approx(np.mean(per_seed_means))
    assert sd == pytest.approx(np.std(per_seed_means, ddof=1))
    md = claims.verdicts_markdown(claims.check_claims(df))
    assert "| 5 | No robot arrives for w1 < 0.3. | **does not hold** | 1/2 |" in md
    assert ("claim 5: DOES NOT HOLD over the 2 seeds together; seed by seed it holds on 1 of 2"
            in claims.verdicts_text([v]))
