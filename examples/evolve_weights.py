"""Tune the paper's weights and gain (w1, w2, avoidance gain) with CMA-ES, through the
learning environment, for arrivals minus collisions on the paper's square9, and compare
with the paper's best Table 1 cell on fresh seeds (docs/guide/learning.md).

    pip install 'swarmphys[rl,plot]'
    python examples/evolve_weights.py --generations 6 --popsize 6

The metric of an episode is ``arrived − collision_episodes`` (robots that reached the
target, minus the collision episodes of every category); a policy's score is its mean
over seeds. The paper's Table 1 cells are evaluated on the *test* seeds and the best
of them is the baseline (chosen on the test seeds, so it is an optimistic baseline);
CMA-ES only ever sees the *training* seeds, disjoint from the test seeds.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import cma
import numpy as np

from swarmphys import load_scenario
from swarmphys.envs import BehaviorPolicy, evaluate
from swarmphys.experiments.reproduce.paper import TABLE_1

SCENARIO = "paper/square9"
LOW = np.array([0.01, 0.01, 1e-5])
"""Lower bounds of (w1, w2, gain m²/s); the search runs on log10 of them."""
HIGH = np.array([10.0, 10.0, 0.1])


def policy(sc, w1: float, w2: float, gain: float) -> BehaviorPolicy:
    b = {name: dict(p) for name, p in sc.behaviors.items()}
    b["avoid_collision"].update(weight=float(w1), gain=float(gain))
    b["move_to_goal"].update(weight=float(w2))
    return BehaviorPolicy(b, sc.robots.max_speed)


def score(sc, params, seeds, jobs: int) -> tuple[float, dict]:
    df = evaluate(policy(sc, *params), sc, seeds, jobs=jobs)
    metric = df["arrived"] - df["collision_episodes"]
    return float(metric.mean()), {"arrived": float(df["arrived"].mean()),
                                  "collision_episodes": float(df["collision_episodes"].mean()),
                                  "per_seed": metric.tolist()}


def from_x(x) -> np.ndarray:
    return np.clip(10.0 ** np.asarray(x), LOW, HIGH)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generations", type=int, default=6)
    ap.add_argument("--popsize", type=int, default=6)
    ap.add_argument("--train-seeds", type=int, default=2)
    ap.add_argument("--test-seeds", type=int, default=4)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--plot", default="docs/assets/evolve_weights.png")
    ap.add_argument("--json", default=None, help="write the numbers here")
    args = ap.parse_args(argv)
    sc = load_scenario(SCENARIO)
    gain0 = sc.behaviors["avoid_collision"]["gain"]
    train = list(range(args.train_seeds))
    test = list(range(1000, 1000 + args.test_seeds))
    t0 = time.perf_counter()

    cells = []
    for row in TABLE_1:
        s, detail = score(sc, (row.w1, row.w2, gain0), test, args.jobs)
        cells.append({"w1": row.w1, "w2": row.w2, "score": s, **detail})
        print(f"Table 1 w1={row.w1:g} w2={row.w2:g}: {s:+.2f} on the test seeds", flush=True)
    best_cell = max(cells, key=lambda c: c["score"])

    start = np.log10([best_cell["w1"], best_cell["w2"], gain0])
    es = cma.CMAEvolutionStrategy(start, 0.5, {
        "popsize": args.popsize, "seed": 1, "verbose": -9,
        "bounds": [np.log10(LOW).tolist(), np.log10(HIGH).tolist()]})
    curve = []
    for g in range(args.generations):
        xs = es.ask()
        fits = [score(sc, from_x(x), train, args.jobs)[0] for x in xs]
        es.tell(xs, [-f for f in fits])
        curve.append({"generation": g + 1, "best": max(fits), "mean": float(np.mean(fits)),
                      "evaluations": (g + 1) * args.popsize * len(train)})
        print(f"generation {g + 1}: best {max(fits):+.2f}, mean {np.mean(fits):+.2f} "
              f"(training seeds)", flush=True)
    tuned = from_x(es.result.xfavorite)
    tuned_best = from_x(es.result.xbest)
    candidates = {"mean": tuned, "best": tuned_best}
    finals = {k: score(sc, v, test, args.jobs) for k, v in candidates.items()}
    pick = max(finals, key=lambda k: score(sc, candidates[k], train, args.jobs)[0])
    final_score, final_detail = finals[pick]
    result = {
        "scenario": SCENARIO, "train_seeds": train, "test_seeds": test,
        "best_table1_cell": best_cell, "table1": cells, "curve": curve,
        "tuned": {"w1": candidates[pick][0], "w2": candidates[pick][1],
                  "gain": candidates[pick][2], "chosen_by": f"CMA-ES {pick} (training seeds)",
                  "score": final_score, **final_detail},
        "beats_best_cell": final_score > best_cell["score"],
        "wall_time_s": time.perf_counter() - t0,
    }
    result["tuned"] = {k: (float(v) if isinstance(v, (np.floating, float)) else v)
                       for k, v in result["tuned"].items()}
    print(f"best Table 1 cell (w1={best_cell['w1']:g}, w2={best_cell['w2']:g}): "
          f"{best_cell['score']:+.2f} on test seeds {test}")
    t = result["tuned"]
    print(f"tuned (w1={t['w1']:.3g}, w2={t['w2']:.3g}, gain={t['gain']:.3g}): "
          f"{t['score']:+.2f} on the same test seeds; beats the cell: "
          f"{result['beats_best_cell']}")
    if args.plot:
        _plot(curve, best_cell, final_score, args.plot)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(result, fh, indent=2)
    return result


def _plot(curve, best_cell, final_score, path: str) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 3.6), dpi=120)
    ax = fig.add_subplot()
    gens = [c["generation"] for c in curve]
    ax.plot(gens, [c["best"] for c in curve], "o-", label="best of generation (training)")
    ax.plot(gens, [c["mean"] for c in curve], "s--", label="mean of generation (training)")
    ax.axhline(best_cell["score"], color="tab:red",
               label=f"best Table 1 cell w1={best_cell['w1']:g}, w2={best_cell['w2']:g} (test)")
    ax.plot([gens[-1]], [final_score], "*", ms=14, color="tab:green",
            label="tuned, on the test seeds")
    ax.set_xlabel("CMA-ES generation")
    ax.set_ylabel("arrived − collision episodes")
    ax.set_title("paper/square9: CMA-ES on (w1, w2, gain)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    if not math.isfinite(final_score):
        raise ValueError("final score is not finite")
    fig.tight_layout()
    fig.savefig(path)


if __name__ == "__main__":
    main()
