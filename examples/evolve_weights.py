"""Evolve a controller for the paper's square9 with CMA-ES, through the learning
environment, and compare it with the paper's best Table 1 cell on fresh seeds
(docs/guide/learning.md).

    pip install 'swarmphys[rl,plot]'
    python examples/evolve_weights.py --jobs 2 --budget-minutes 20
    python examples/evolve_weights.py --family linear --jobs 2 --budget-minutes 22

Two families of controllers (``--family``):

- ``weights`` (the default): the paper's controller (eq. 4) with every knob the
  scenario's behaviors have: w1 and the avoidance gain, w2 and the goal speed, the
  keep-distance weight w3 and its gain (eq. 2; the paper switches it off), and a top
  speed of the command; CMA-ES searches their log10, from the best Table 1 cell.
- ``linear``: the best Table 1 cell's controller plus a learned residual,
  ``action = clip(builtin / max_speed + tanh(W·φ + b))`` with φ the robot's
  observation (lidar proximities 1 − reading / range, target − position and
  leader − position in m, velocity in m/s): 2 × 18 + 2 = 38 numbers, from 0 (the
  cell itself).

Both beat the best cell on 40 test seeds, the residual by more (the guide has the
numbers).

The score of an episode is ``arrived − collision_episodes − left_behind``: +1 for each
robot that reached the target, −1 for each collision episode (every category), −1 for
each robot still driving (or standing) when the run ended, by a stall or ``max_steps``.
A swarm that stands still scores −9, one that crashes every robot into its neighbour
about −4.5, a perfect one +9: neither standing still nor crashing early beats arriving.
A policy's score is its mean over seeds.

The protocol is hard on the example: the paper's best Table 1 cells (most arrivals; or
every cell, ``--cells all``) are scored on the *test* seeds and the best of them is the
baseline (chosen on the test seeds: an optimistic baseline);
CMA-ES only sees the *training* seeds; the evolved controller is then scored on the
same test seeds, and the comparison is paired seed by seed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import cma
import numpy as np

from swarmphys import load_scenario, scenario_from_data
from swarmphys.core.controller import Controller, clip_speed
from swarmphys.envs import evaluate_population
from swarmphys.experiments.reproduce.paper import TABLE_1

SCENARIO = "paper/square9"
TEST_SEED0 = 1000
"""Test seeds are TEST_SEED0, TEST_SEED0 + 1, …; training seeds 0, 1, …: disjoint."""

KNOBS = [  # (name, lower bound, upper bound); the weights family searches log10 of them
    ("w1", 0.01, 10.0),                 # avoid_collision.weight
    ("gain", 1e-5, 0.1),                # avoid_collision.gain, m²/s: |V| = gain / d
    ("w2", 0.01, 10.0),                 # move_to_goal.weight
    ("speed", 0.01, 1.0),               # move_to_goal.speed, m/s
    ("w3", 1e-3, 10.0),                 # keep_distance.weight (eq. 2)
    ("keep_gain", 0.01, 10.0),          # keep_distance.gain, 1/s
    ("top_speed", 0.01, 0.3),           # the command's top speed, m/s (≤ robots.max_speed)
]
LINEAR_BOUND = 5.0
"""|W|, |b| ≤ this in the linear family (tanh saturates well before)."""


@dataclass
class Policy:
    """The behavior-based controller (eq. 1/4) with ``behaviors`` and a top speed, plus
    an optional linear residual ``tanh(W·φ + b)``, as an env policy (actions in units
    of the scenario's ``max_speed``). Picklable, for worker processes."""

    behaviors: dict[str, dict[str, Any]]
    max_speed: float
    top_speed: float
    W: np.ndarray | None = None
    b: np.ndarray | None = None
    _controller: Any = field(default=None, repr=False)

    def __call__(self, obs: np.ndarray, sensed) -> np.ndarray:
        if self._controller is None:
            self._controller = Controller(scenario_from_data(
                {"behaviors": self.behaviors, "robots": {"max_speed": self.top_speed}}))
        a = self._controller.command(sensed) / self.max_speed
        if self.W is not None:
            a = clip_speed(a + np.tanh(features(obs) @ self.W.T + self.b),
                           self.top_speed / self.max_speed)
        return a

    def __getstate__(self):
        return {**self.__dict__, "_controller": None}


def features(obs: np.ndarray) -> np.ndarray:
    """φ of the env's default observation (lidar R, target 2, leader 2, velocity 2): the
    lidar as proximities, 1 − reading / range (0 = nothing in range, so a ray that sees
    nothing adds nothing), the rest as the env gives it (m, m/s)."""
    phi = np.asarray(obs, dtype=np.float64).copy()
    rays = phi.shape[1] - 6
    phi[:, :rays] = 1.0 - phi[:, :rays]
    return phi


def cell_behaviors(sc, w1: float, w2: float) -> dict[str, dict[str, Any]]:
    """The scenario's behaviors with Table 1's w1 and w2 (the scenario's gain, speed)."""
    b = {name: dict(p) for name, p in sc.behaviors.items()}
    b["avoid_collision"]["weight"] = float(w1)
    b["move_to_goal"]["weight"] = float(w2)
    return b


class Weights:
    """Family ``weights``: x = log10 of the :data:`KNOBS`."""

    name = "weights"

    def __init__(self, sc, cell: dict) -> None:
        self.sc = sc
        self.low = np.log10([k[1] for k in KNOBS])
        self.high = np.log10([k[2] for k in KNOBS])
        b = sc.behaviors
        self.start = np.log10([cell["w1"], b["avoid_collision"]["gain"], cell["w2"],
                               b["move_to_goal"]["speed"], 1e-3, 1.0,
                               sc.robots.max_speed])
        self.sigma = 0.5

    def params(self, x) -> dict[str, float]:
        v = 10.0 ** np.clip(np.asarray(x, float), self.low, self.high)
        return {k[0]: float(p) for k, p in zip(KNOBS, v)}

    def policy(self, x) -> Policy:
        p = self.params(x)
        b = {name: dict(q) for name, q in self.sc.behaviors.items()}
        b["avoid_collision"].update(weight=p["w1"], gain=p["gain"])
        b["move_to_goal"].update(weight=p["w2"], speed=p["speed"])
        b["keep_distance"] = {"weight": p["w3"], "gain": p["keep_gain"]}
        return Policy(b, self.sc.robots.max_speed, p["top_speed"])

    def describe(self, x) -> str:
        return " ".join(f"{k}={v:.3g}" for k, v in self.params(x).items())


class Linear:
    """Family ``linear``: x = (W row by row, b), 2 × (K + 1) numbers; 0 is the cell."""

    name = "linear"

    def __init__(self, sc, cell: dict) -> None:
        self.sc, self.cell = sc, cell
        self.k = sc.robots.lidar.rays + 6
        n = 2 * (self.k + 1)
        self.low, self.high = np.full(n, -LINEAR_BOUND), np.full(n, LINEAR_BOUND)
        self.start = np.zeros(n)
        self.sigma = 0.5

    def params(self, x) -> dict[str, list]:
        x = np.clip(np.asarray(x, float), self.low, self.high)
        w = x[:2 * self.k].reshape(2, self.k)
        return {"W": w.tolist(), "b": x[2 * self.k:].tolist()}

    def policy(self, x) -> Policy:
        p = self.params(x)
        ms = self.sc.robots.max_speed
        return Policy(cell_behaviors(self.sc, self.cell["w1"], self.cell["w2"]), ms, ms,
                      np.array(p["W"]), np.array(p["b"]))

    def describe(self, x) -> str:
        x = np.asarray(x, float)
        return f"|W|={np.abs(x[:2 * self.k]).max():.2f} max, b=({x[-2]:+.2f}, {x[-1]:+.2f})"


FAMILIES = {"weights": Weights, "linear": Linear}
PLOT = {"weights": "docs/assets/evolve_weights.png",
        "linear": "docs/assets/evolve_weights_linear.png"}
"""Each family's default ``--plot``, the figure docs/guide/learning.md shows."""


def episode_scores(df):
    """Per episode: arrived − collision episodes − robots left behind (still active)."""
    return df["arrived"] - df["collision_episodes"] - df["active"]


def score_all(sc, policies: list, seeds: list[int], jobs: int,
              max_steps: int | None = None) -> list[dict]:
    """Each policy's mean score over ``seeds`` and its details, in one sweep."""
    df = evaluate_population(policies, sc, seeds, jobs=jobs, max_steps=max_steps)
    df = df.assign(score=episode_scores(df))
    out = []
    for k in range(len(policies)):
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


def paired(a: list[int], b: list[int]) -> dict:
    """Mean and standard error of the per-seed differences a − b, and wins/ties/losses."""
    d = np.asarray(a, float) - np.asarray(b, float)
    se = float(d.std(ddof=1) / math.sqrt(len(d))) if len(d) > 1 else float("nan")
    return {"mean": float(d.mean()), "se": se, "wins": int((d > 0).sum()),
            "ties": int((d == 0).sum()), "losses": int((d < 0).sum())}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=sorted(FAMILIES), default="weights",
                    help="what CMA-ES tunes (see the module's docstring)")
    ap.add_argument("--generations", type=int, default=100, help="at most this many")
    ap.add_argument("--popsize", type=int, default=0,
                    help="candidates per generation (0: CMA-ES's default, 4 + 3 ln n)")
    ap.add_argument("--train-seeds", type=int, default=4)
    ap.add_argument("--train-max-steps", type=int, default=0,
                    help="cut training episodes at this many steps (0: the scenario's "
                         "8000; the linear family's default is 2000)")
    ap.add_argument("--test-seeds", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (≤ 2 advised)")
    ap.add_argument("--cells", choices=("best", "all"), default="best",
                    help="baseline candidates: the Table 1 cells with the most arrivals in "
                         "the paper (7 of 9: w1 0.6 and 0.8, w2 0.1), or all 16")
    ap.add_argument("--budget-minutes", type=float, default=20.0,
                    help="start no CMA-ES generation after this many minutes of wall time")
    ap.add_argument("--max-steps", type=int, default=0,
                    help="cut every episode at this many steps (0: the scenario's 8000; "
                         "for a quick try only, the documented run keeps the scenario's)")
    ap.add_argument("--plot", default=None,
                    help="the learning curve's figure ('' for none; default "
                         "docs/assets/evolve_weights.png, evolve_weights_linear.png for "
                         "--family linear)")
    ap.add_argument("--json", default=None, help="write the numbers here")
    args = ap.parse_args(argv)
    for name in ("generations", "train_seeds", "test_seeds", "jobs"):
        if getattr(args, name) < (2 if name == "test_seeds" else 1):
            ap.error(f"--{name.replace('_', '-')} is too small: {getattr(args, name)}")
    if args.popsize == 1 or args.popsize < 0:
        ap.error(f"--popsize is too small: {args.popsize}")
    for name in ("train_max_steps", "max_steps"):
        if getattr(args, name) < 0:
            ap.error(f"--{name.replace('_', '-')} is negative: {getattr(args, name)}")
    if not args.budget_minutes >= 0:
        ap.error(f"--budget-minutes: expected a number of minutes ≥ 0, found "
                 f"{args.budget_minutes:g}")
    if args.plot is None:
        args.plot = PLOT[args.family]
    for option, path in (("--plot", args.plot), ("--json", args.json)):
        folder = os.path.dirname(path or "") or "."
        if path and not os.path.isdir(folder):
            ap.error(f"{option} {path}: the folder {folder} does not exist")
    sc = load_scenario(SCENARIO)
    if args.max_steps:
        sc = scenario_from_data(sc.to_data(), seed=sc.seed,
                                overrides=[f"max_steps={args.max_steps}"])
    train_cap = args.train_max_steps or (2000 if args.family == "linear" else None)
    if train_cap is not None:
        train_cap = min(train_cap, sc.max_steps)
    ms = sc.robots.max_speed
    train = list(range(args.train_seeds))
    test = list(range(TEST_SEED0, TEST_SEED0 + args.test_seeds))
    t0 = time.perf_counter()

    rows = TABLE_1 if args.cells == "all" else \
        [r for r in TABLE_1 if r.arrived == max(t.arrived for t in TABLE_1)]
    grid = [Policy(cell_behaviors(sc, r.w1, r.w2), ms, ms) for r in rows]
    scored = score_all(sc, grid + [Policy(cell_behaviors(sc, 0.0, 0.0), ms, ms)], test,
                       args.jobs)
    still = scored.pop()  # w1 = w2 = 0: a swarm that stands still
    gain0 = sc.behaviors["avoid_collision"]["gain"]
    cells = [{"w1": r.w1, "w2": r.w2, "gain": gain0, **s} for r, s in zip(rows, scored)]
    for c in cells:
        print(f"Table 1 w1={c['w1']:g} w2={c['w2']:g}: {c['score']:+.2f} ± {c['sd']:.2f} "
              f"on the test seeds", flush=True)
    print(f"standing still: {still['score']:+.2f}", flush=True)
    best_cell = max(cells, key=lambda c: c["score"])

    fam = FAMILIES[args.family](sc, best_cell)
    opts = {"seed": 1, "verbose": -9, "bounds": [fam.low.tolist(), fam.high.tolist()]}
    if args.popsize:
        opts["popsize"] = args.popsize
    es = cma.CMAEvolutionStrategy(fam.start, fam.sigma, opts)
    curve = []
    best_seen = (-math.inf, None)
    episodes = 0
    for g in range(args.generations):
        if time.perf_counter() - t0 > 60 * args.budget_minutes:
            print(f"budget of {args.budget_minutes:g} min reached after {g} generations")
            break
        xs = es.ask()
        fits = [r["score"] for r in score_all(sc, [fam.policy(x) for x in xs], train,
                                              args.jobs, train_cap)]
        episodes += len(xs) * len(train)
        es.tell(xs, [-f for f in fits])
        k = int(np.argmax(fits))
        if fits[k] > best_seen[0]:
            best_seen = (fits[k], np.array(xs[k]))
        curve.append({"generation": g + 1, "best": max(fits), "mean": float(np.mean(fits)),
                      "episodes": episodes, "minutes": (time.perf_counter() - t0) / 60,
                      "distribution_mean": fam.params(es.result.xfavorite)})
        print(f"generation {g + 1}: best {max(fits):+.2f}, mean {np.mean(fits):+.2f} "
              f"(training seeds, {episodes} episodes, "
              f"{curve[-1]['minutes']:.1f} min); distribution mean "
              f"{fam.describe(es.result.xfavorite)}", flush=True)
    mean_x = np.array(es.result.xfavorite)
    mean_train = score_all(sc, [fam.policy(mean_x)], train, args.jobs, train_cap)[0]["score"]
    pick, chosen = ("distribution mean", mean_x) if mean_train >= best_seen[0] \
        else ("best candidate", best_seen[1])
    final = score_all(sc, [fam.policy(chosen)], test, args.jobs)[0]
    result = {
        "scenario": SCENARIO, "family": fam.name, "cells": args.cells,
        "metric": "arrived - collision_episodes - left_behind",
        "train_seeds": train, "train_max_steps": train_cap, "test_seeds": test,
        "popsize": es.popsize, "best_table1_cell": best_cell,
        "table1": cells, "standing_still": still, "curve": curve,
        "generations": len(curve), "training_episodes": episodes,
        "tuned": {**fam.params(chosen),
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
    print(f"evolved ({fam.name}: {fam.describe(chosen)}; {pick}): {final['score']:+.2f} ± "
          f"{final['sd']:.2f} on the same seeds; paired difference {p['mean']:+.2f} ± "
          f"{p['se']:.2f} (se), {p['wins']} wins, {p['ties']} ties, {p['losses']} losses; "
          f"{len(curve)} generations, {episodes} training episodes, "
          f"{result['wall_time_s'] / 60:.1f} min")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(result, fh, indent=2)
    if args.plot:
        _plot(result, args.plot)
    return result


def _plot(result: dict, path: str) -> None:
    from matplotlib.figure import Figure

    curve, cell, tuned = result["curve"], result["best_table1_cell"], result["tuned"]
    n = len(result["test_seeds"])
    fig = Figure(figsize=(6.4, 3.8), dpi=120)
    ax = fig.add_subplot()
    gens = [c["generation"] for c in curve]
    ax.plot(gens, [c["best"] for c in curve], "o-", ms=3,
            label="best of generation (training seeds)")
    ax.plot(gens, [c["mean"] for c in curve], "s--", ms=3,
            label="mean of generation (training seeds)")
    se = cell["sd"] / math.sqrt(n)
    ax.axhline(cell["score"], color="tab:red",
               label=f"best Table 1 cell w1={cell['w1']:g}, w2={cell['w2']:g} "
                     f"({n} test seeds, ± se)")
    ax.axhspan(cell["score"] - se, cell["score"] + se, color="tab:red", alpha=0.15)
    x = (gens[-1] if gens else 0) + 0.5
    ax.errorbar([x], [tuned["score"]], yerr=[tuned["sd"] / math.sqrt(n)], fmt="*", ms=14,
                color="tab:green", label=f"evolved, on the same {n} test seeds (± se)")
    ax.set_xlabel("CMA-ES generation")
    ax.set_ylabel("arrived − collisions − left behind")
    ax.set_ylim(-9.5, 9.5)
    ax.set_title(f"paper/square9: CMA-ES, family {result['family']}")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)


if __name__ == "__main__":
    main()
