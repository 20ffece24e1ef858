"""Tune the paper's weights and gain (w1, w2, avoidance gain) with CMA-ES, through the
learning environment, on the paper's square9, and compare with the paper's best Table 1
cell on fresh seeds (docs/guide/learning.md).

    pip install 'swarmphys[rl,plot]'
    python examples/evolve_weights.py --jobs 2 --budget-minutes 25

The score of an episode is ``arrived − collision_episodes − left_behind``: +1 for each
robot that reached the target, −1 for each collision episode (every category), −1 for
each robot still driving (or standing) when the run ended, by a stall or ``max_steps``.
A swarm that stands still scores −9, one that crashes every robot into its neighbour
about −4.5, a perfect one +9: neither standing still nor crashing early beats arriving.
A policy's score is its mean over seeds.

The protocol is hard on the example: the paper's best Table 1 cells (most arrivals; or
every cell, ``--cells all``) are scored on the *test* seeds and the best of them is the
baseline (chosen on the test seeds: an optimistic baseline);
CMA-ES only sees the *training* seeds; the tuned parameters are then scored on the same
test seeds, and the comparison is paired seed by seed.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import cma
import numpy as np

from swarmphys import load_scenario
from swarmphys.envs import BehaviorPolicy, evaluate_population
from swarmphys.experiments.reproduce.paper import TABLE_1

SCENARIO = "paper/square9"
LOW = np.array([0.01, 0.01, 1e-5])
"""Lower bounds of (w1, w2, gain m²/s); the search runs on log10 of them."""
HIGH = np.array([10.0, 10.0, 0.1])
TEST_SEED0 = 1000
"""Test seeds are TEST_SEED0, TEST_SEED0 + 1, …; training seeds 0, 1, …: disjoint."""


def policy(sc, w1: float, w2: float, gain: float) -> BehaviorPolicy:
    """The scenario's controller (eq. 4) with weights w1, w2 and avoidance gain (m²/s)."""
    b = {name: dict(p) for name, p in sc.behaviors.items()}
    b["avoid_collision"].update(weight=float(w1), gain=float(gain))
    b["move_to_goal"].update(weight=float(w2))
    return BehaviorPolicy(b, sc.robots.max_speed)


def episode_scores(df):
    """Per episode: arrived − collision episodes − robots left behind (still active)."""
    return df["arrived"] - df["collision_episodes"] - df["active"]


def score_all(sc, params: list, seeds: list[int], jobs: int) -> list[dict]:
    """Each parameter triple's mean score over ``seeds`` and its details, in one sweep."""
    df = evaluate_population([policy(sc, *p) for p in params], sc, seeds, jobs=jobs)
    df = df.assign(score=episode_scores(df))
    out = []
    for k in range(len(params)):
        d = df[df["policy"] == k]
        out.append({"score": float(d["score"].mean()),
                    "sd": float(d["score"].std(ddof=1)) if len(d) > 1 else 0.0,
                    "arrived": float(d["arrived"].mean()),
                    "collision_episodes": float(d["collision_episodes"].mean()),
                    "left_behind": float(d["active"].mean()),
                    "arrived_minus_collisions": float((d["arrived"]
                                                       - d["collision_episodes"]).mean()),
                    "steps": float(d["steps"].mean()),
                    "per_seed": d["score"].astype(int).tolist()})
    return out


def from_x(x) -> np.ndarray:
    return np.clip(10.0 ** np.asarray(x), LOW, HIGH)


def paired(a: list[int], b: list[int]) -> dict:
    """Mean and standard error of the per-seed differences a − b, and wins/ties/losses."""
    d = np.asarray(a, float) - np.asarray(b, float)
    se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else float("nan")
    return {"mean": float(d.mean()), "se": se, "wins": int((d > 0).sum()),
            "ties": int((d == 0).sum()), "losses": int((d < 0).sum())}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=8, help="at most this many")
    ap.add_argument("--popsize", type=int, default=6)
    ap.add_argument("--train-seeds", type=int, default=4)
    ap.add_argument("--test-seeds", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (≤ 2 advised)")
    ap.add_argument("--cells", choices=("best", "all"), default="best",
                    help="baseline candidates: the Table 1 cells with the most arrivals in "
                         "the paper (7 of 9: w1 0.6 and 0.8, w2 0.1), or all 16")
    ap.add_argument("--budget-minutes", type=float, default=20.0,
                    help="start no CMA-ES generation after this many minutes of wall time")
    ap.add_argument("--plot", default="docs/assets/evolve_weights.png")
    ap.add_argument("--json", default=None, help="write the numbers here")
    args = ap.parse_args(argv)
    for name in ("generations", "popsize", "train_seeds", "test_seeds", "jobs"):
        if getattr(args, name) < (2 if name in ("popsize", "test_seeds") else 1):
            ap.error(f"--{name.replace('_', '-')} is too small: {getattr(args, name)}")
    sc = load_scenario(SCENARIO)
    gain0 = sc.behaviors["avoid_collision"]["gain"]
    train = list(range(args.train_seeds))
    test = list(range(TEST_SEED0, TEST_SEED0 + args.test_seeds))
    t0 = time.perf_counter()

    rows = TABLE_1 if args.cells == "all" else \
        [r for r in TABLE_1 if r.arrived == max(t.arrived for t in TABLE_1)]
    grid = [(row.w1, row.w2, gain0) for row in rows]
    scored = score_all(sc, grid + [(0.0, 0.0, gain0)], test, args.jobs)
    still = scored.pop()  # w1 = w2 = 0: a swarm that stands still
    cells = [{"w1": w1, "w2": w2, "gain": g, **r} for (w1, w2, g), r in zip(grid, scored)]
    for c in cells:
        print(f"Table 1 w1={c['w1']:g} w2={c['w2']:g}: {c['score']:+.2f} ± {c['sd']:.2f} "
              f"on the test seeds", flush=True)
    print(f"standing still: {still['score']:+.2f}", flush=True)
    best_cell = max(cells, key=lambda c: c["score"])

    start = np.log10([best_cell["w1"], best_cell["w2"], gain0])
    es = cma.CMAEvolutionStrategy(start, 0.5, {
        "popsize": args.popsize, "seed": 1, "verbose": -9,
        "bounds": [np.log10(LOW).tolist(), np.log10(HIGH).tolist()]})
    curve = []
    best_seen = (-math.inf, None)
    for g in range(args.generations):
        if time.perf_counter() - t0 > 60 * args.budget_minutes:
            print(f"budget of {args.budget_minutes:g} min reached after {g} generations")
            break
        xs = es.ask()
        fits = [r["score"] for r in score_all(sc, [from_x(x) for x in xs], train, args.jobs)]
        es.tell(xs, [-f for f in fits])
        k = int(np.argmax(fits))
        if fits[k] > best_seen[0]:
            best_seen = (fits[k], from_x(xs[k]))
        m = from_x(es.result.xfavorite)
        curve.append({"generation": g + 1, "best": max(fits), "mean": float(np.mean(fits)),
                      "episodes": (g + 1) * args.popsize * len(train),
                      "w1": float(m[0]), "w2": float(m[1]), "gain": float(m[2]),
                      "minutes": (time.perf_counter() - t0) / 60})
        print(f"generation {g + 1}: best {max(fits):+.2f}, mean {np.mean(fits):+.2f} "
              f"(training seeds); distribution mean w1={m[0]:.3g} w2={m[1]:.3g} "
              f"gain={m[2]:.3g}", flush=True)
    mean_x = from_x(es.result.xfavorite)
    mean_train = score_all(sc, [mean_x], train, args.jobs)[0]["score"]
    pick, chosen = ("distribution mean", mean_x) if mean_train >= best_seen[0] \
        else ("best candidate", best_seen[1])
    final = score_all(sc, [chosen], test, args.jobs)[0]
    result = {
        "scenario": SCENARIO, "cells": args.cells,
        "metric": "arrived - collision_episodes - left_behind",
        "train_seeds": train, "test_seeds": test, "best_table1_cell": best_cell,
        "table1": cells, "standing_still": still, "curve": curve,
        "tuned": {"w1": float(chosen[0]), "w2": float(chosen[1]), "gain": float(chosen[2]),
                  "chosen_by": f"CMA-ES {pick} (training seeds: distribution mean "
                               f"{mean_train:+.2f}, best candidate {best_seen[0]:+.2f})",
                  **final},
        "paired_vs_best_cell": paired(final["per_seed"], best_cell["per_seed"]),
        "wall_time_s": time.perf_counter() - t0,
    }
    p = result["paired_vs_best_cell"]
    result["beats_best_cell"] = p["mean"] > 0
    result["beats_by_two_se"] = p["mean"] > 2 * p["se"]
    print(f"best Table 1 cell (w1={best_cell['w1']:g}, w2={best_cell['w2']:g}): "
          f"{best_cell['score']:+.2f} ± {best_cell['sd']:.2f} (sd) on {len(test)} test seeds")
    t = result["tuned"]
    print(f"tuned (w1={t['w1']:.3g}, w2={t['w2']:.3g}, gain={t['gain']:.3g}): "
          f"{t['score']:+.2f} ± {t['sd']:.2f} on the same seeds; paired difference "
          f"{p['mean']:+.2f} ± {p['se']:.2f} (se), {p['wins']} wins, {p['ties']} ties, "
          f"{p['losses']} losses")
    if args.plot:
        _plot(result, args.plot)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(result, fh, indent=2)
    return result


def _plot(result: dict, path: str) -> None:
    from matplotlib.figure import Figure

    curve, cell, tuned = result["curve"], result["best_table1_cell"], result["tuned"]
    n = len(result["test_seeds"])
    fig = Figure(figsize=(6.4, 3.8), dpi=120)
    ax = fig.add_subplot()
    gens = [c["generation"] for c in curve]
    ax.plot(gens, [c["best"] for c in curve], "o-", label="best of generation (training seeds)")
    ax.plot(gens, [c["mean"] for c in curve], "s--",
            label="mean of generation (training seeds)")
    se = cell["sd"] / math.sqrt(n)
    ax.axhline(cell["score"], color="tab:red",
               label=f"best Table 1 cell w1={cell['w1']:g}, w2={cell['w2']:g} "
                     f"({n} test seeds, ± se)")
    ax.axhspan(cell["score"] - se, cell["score"] + se, color="tab:red", alpha=0.15)
    x = (gens[-1] if gens else 0) + 0.5
    ax.errorbar([x], [tuned["score"]], yerr=[tuned["sd"] / math.sqrt(n)], fmt="*", ms=14,
                color="tab:green", label=f"tuned, on the same {n} test seeds (± se)")
    ax.set_xlabel("CMA-ES generation")
    ax.set_ylabel("arrived − collisions − left behind")
    ax.set_title("paper/square9: CMA-ES on (w1, w2, gain)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)


if __name__ == "__main__":
    main()
