"""The seven claim checks on synthetic results that satisfy and that violate each."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra


from swarmphys.experiments.reproduce import claims  # noqa: E402
from swarmphys.experiments.reproduce.paper import W1, W2  # noqa: E402

W1S = (0.1, 0.2, 0.3, 0.6, 1.0, 2.0, 4.0, 6.0, 8.0, 10.0)
W2S = (0.1, 0.2, 0.3, 1.0, 1.5, 2.0, 2.5, 3.0)


def frame(fn, seeds=(1,), w1s=W1S, w2s=W2S) -> pd.DataFrame:
    """One row per (w1, w2, seed) with the columns ``fn(w1, w2, seed)`` returns."""
    rows = []
    for a, b, s in itertools.product(w1s, w2s, seeds):
        r = {"arrived": 0, "last_arrival_step": None, "robot_robot_episodes": 0}
        r.update(fn(a, b, s))
        if claims.MOVING in r:  # the rest of a run's robot–robot episodes are with wrecks
            r["robot_robot_episodes"] = r[claims.MOVING] + r.pop("wrecks", 0)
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
            claims.MOVING: int(a + 2 * b) + s % 2, "wrecks": 3}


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
    """"the collision avoidance speed weight must be at least two and a half times the
    goal achievement speed weight": no arrival below w1 = 2.5 w2 − 0.1, no exceptions."""
    ok = claims.claim_3(frame(lambda a, b, s: {"arrived": 2 if a >= 2.5 * b - 0.1 else 0}))
    assert ok.holds is True and ok.value == 0.0
    # one run of one cell below the line ((0.6, 0.3): 0.6 < 0.65) is enough to fail
    one = claims.claim_3(frame(lambda a, b, s: {
        "arrived": 2 if a >= 2.5 * b or (a, b) == (0.6, 0.3) else 0}))
    assert one.holds is False and one.value == 1.0 and "lowest w1/w2 2" in one.detail
    everywhere = claims.claim_3(frame(lambda a, b, s: {"arrived": 2}))
    below = sum(a < 2.5 * b - 0.1 for a in W1S for b in W2S)
    assert everywhere.holds is False and everywhere.value == below
    assert claims.claim_3(frame(lambda a, b, s: {"arrived": 0})).holds is None


def test_claim_3_per_seed_then_pooled():
    df = frame(lambda a, b, s: {"arrived": 1 if a >= 2.5 * b or (s == 2 and (a, b) == (0.1, 0.1))
                                else 0}, seeds=(1, 2, 3))
    v = {x.number: x for x in claims.check_claims(df)}[3]
    assert [o.holds for o in v.per_seed] == [True, False, True] and v.overall.holds is False
    assert "claim 3: holds on 2/3 seeds; pooled: DOES NOT HOLD" in claims.verdicts_text([v])


FINE_W1 = tuple(k / 10 for k in range(1, 101))


def test_claim_4_rise_to_a_plateau_on_smoothed_curves():
    """"increases to a maximum and in many cases (especially with a small target speed
    weight) keeps this position": on curves smoothed over w1 ± 0.5."""
    plateau = claims.claim_4(frame(lambda a, b, s: {"arrived": min(7, int(3 * a))}))
    assert plateau.holds is True and plateau.value == 1.0
    falling = claims.claim_4(frame(lambda a, b, s: {"arrived": max(0, int(8 - a))}))
    assert falling.holds is False and falling.value == 0.0
    peak_then_drop = claims.claim_4(frame(lambda a, b, s: {"arrived": 7 if a == 1.0 else 1}))
    assert peak_then_drop.holds is False
    # one noisy low cell at the end (3 at w1 = 10) does not break a plateau of 7: smoothed,
    # the end is (5 · 7 + 3) / 6 = 6.33 ≥ 0.75 · 7; unsmoothed it was 3 < 5.25
    noisy = claims.claim_4(frame(lambda a, b, s: {
        "arrived": 3 if a == 10.0 else min(7, int(7 * a))}, w1s=FINE_W1, w2s=(0.1, 0.2)))
    assert noisy.holds is True
    # the curves that keep their maximum are only those at large w2: not the paper's claim
    large_only = claims.claim_4(frame(lambda a, b, s: {
        "arrived": min(7, int(3 * a)) if b >= 1 else max(0, int(8 - a))}))
    assert large_only.holds is False and large_only.value == 0.5


def test_smoothing_by_hand():
    got = claims.smoothed(np.array([0.1, 0.5, 0.6, 2.0]), np.array([1.0, 3.0, 5.0, 9.0]))
    # ±0.5: 0.1 sees 0.1, 0.5, 0.6; 0.5 and 0.6 see the first three; 2.0 only itself
    assert got == pytest.approx([3.0, 3.0, 3.0, 9.0])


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


def test_claim_7_moving_robot_contacts_grow_along_lines_of_constant_ratio():
    """"as both weights increase, the robots start colliding with each other": contacts
    between moving robots, along w1/w2 = const; wrecks are counted beside."""
    grow = claims.claim_7(frame(lambda a, b, s: {claims.MOVING: int(a + 3 * b), "wrecks": 5}))
    assert grow.holds is True and grow.value == pytest.approx(1.0)
    assert "with a wreck" in grow.detail
    # growing with w1 alone but falling with w2 at a fixed ratio: moving contacts fall as
    # both weights grow, whatever the wrecks do (they grow here)
    falls = claims.claim_7(frame(lambda a, b, s: {claims.MOVING: int(20 / (1 + b)),
                                                  "wrecks": int(10 * (a + b))}))
    assert falls.holds is False and falls.value == pytest.approx(-1.0)
    # a function of the ratio only: constant on every line, nothing to correlate
    ratio = claims.claim_7(frame(lambda a, b, s: {claims.MOVING: int(round(a / b, 6))}))
    assert ratio.holds is None
    # today's results: robot–robot episodes with wrecks in them, no moving count
    old = claims.claim_7(frame(lambda a, b, s: {"robot_robot_episodes": int(a + 3 * b)}))
    assert old.holds is None and "not testable" in old.detail and claims.MOVING in old.detail


def test_claim_1_is_marked_true_by_construction():
    v = {x.number: x for x in claims.check_claims(frame(paper_like))}
    assert "by construction" in v[1].note and not v[3].note
    assert "true by construction" in claims.verdicts_markdown(list(v.values()))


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
    assert ("| 5 | No robot arrives for w1 < 0.3. <br>*\"for a value less than 0.3 the "
            "robots do not reach the target at all.\"* | 1/2 | **does not hold** |") in md
    assert "claim 5: holds on 1/2 seeds; pooled: DOES NOT HOLD" in claims.verdicts_text([v])


def test_moving_episodes_split_from_an_events_table():
    """Robot 1 crashes on the obstacle at step 10; robots 0 and 2 touch at step 5 and
    crash (moving–moving); robot 3 drives into wreck 1 at step 20 (an episode with a
    wreck, and robot 3 is a wreck from then on), robots 5 and 4 touch at step 30 (moving),
    and robot 4 touches wreck 3 at step 31."""
    ev = pd.DataFrame([
        {"step": 5, "category": "robot_robot", "robot": 0, "other": "robot:2", "episode": 0,
         "crash": True},
        {"step": 6, "category": "robot_robot", "robot": 0, "other": "robot:2", "episode": 0,
         "crash": False},
        {"step": 10, "category": "robot_obstacle", "robot": 1, "other": "obstacle:0",
         "episode": 1, "crash": True},
        {"step": 20, "category": "robot_robot", "robot": 1, "other": "robot:3", "episode": 2,
         "crash": True},
        {"step": 30, "category": "robot_robot", "robot": 4, "other": "robot:5", "episode": 3,
         "crash": False},
        {"step": 31, "category": "robot_robot", "robot": 3, "other": "robot:4", "episode": 4,
         "crash": False},
    ])
    assert claims.moving_episodes(ev) == {"moving": 2, "with_wreck": 2}
