"""A first calibration study: how far one scenario is from the paper's data.

Runs the 39 listed cells of Tables 1 and 2 and a fixed sample of the cells the
tables imply are zeros (:func:`swarmphys.experiments.reproduce.paper.known_cells`) with a
few seeds, serially (one core), and prints the measures of issue 13's targets:

- ``mae``: mean over the listed cells of |mean arrivals over seeds − paper|;
- ``zero_mean``: mean arrivals over the sampled zero cells;
- ``recall``: listed cells where we have an arrival (mean ≥ 0.5 robots) / 39;
- ``precision``: of the evaluated cells where we have an arrival, those listed;
- ``steps_err``: median over listed cells with an arrival of
  |median last-arrival step − paper| / paper.

    python scripts/calibration_study.py --set behaviors.avoid_collision.gain=0.002
    python scripts/calibration_study.py --scenario scenarios/paper/square9.yaml --seeds 3

``--json FILE`` appends one line per call (overrides, measures, per-cell rows).
``--search N`` evaluates N combinations drawn (fixed generator) from
:data:`SEARCH`, on top of the ``--set`` overrides, one line each.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from swarmphys.experiments.reproduce.paper import W1, W2, listed_cells, zero_cells  # noqa: E402
from swarmphys.experiments.sweep import run_one  # noqa: E402
from swarmphys.spec.loading import read_yaml_file  # noqa: E402

SEARCH: dict[str, tuple] = {
    "behaviors.avoid_collision.gain": (0.0007, 0.001, 0.0015, 0.002),
    "obstacles.0.radius": (0.5, 0.6, 0.7),
    "target.radius": (0.8, 1.0, 1.2, 1.5),
    "robots.formation.spacing": (0.3, 0.4, 0.5, 0.6),
    "robots.lidar.range": (0.35, 0.5, 0.75, 1.0),
    "collisions.crash_speed": tuple(
        f"{{robot_robot: {v}, robot_obstacle: 0.001, robot_wall: 0.001}}"
        for v in (0.001, 0.05, 0.1, 0.2)),
}
"""Scenario values the paper leaves open, and the values ``--search`` draws from."""


def zero_sample(n: int) -> list:
    """The unlisted Table 1 cells at w2 ≤ 0.3 (the zeros next to the listed ones),
    then cells drawn from the other zeros with a fixed generator."""
    zeros = zero_cells()
    near = [c for c in zeros if c.w1 <= 1.0 and c.w2 <= 0.3 and c.w1 >= 0.3]
    rest = [c for c in zeros if c not in near]
    pick = np.random.default_rng(0).choice(len(rest), size=max(0, n - len(near)),
                                           replace=False)
    return near + [rest[i] for i in sorted(pick)]


def study(scenario: str, overrides: list[str], seeds: list[int], zeros: int) -> dict:
    _, data, _ = read_yaml_file(scenario)
    cells = [(c, True) for c in listed_cells()] + [(c, False) for c in zero_sample(zeros)]
    rows, t0 = [], time.perf_counter()
    for c, listed in cells:
        arrived, steps = [], []
        for s in seeds:
            _, m = run_one(0, data, (*overrides, f"{W1}={c.w1}", f"{W2}={c.w2}"), s)
            arrived.append(m["arrived"])
            if m["last_arrival_step"] is not None:
                steps.append(m["last_arrival_step"])
        rows.append({"w1": c.w1, "w2": c.w2, "paper": c.arrived, "paper_steps": c.steps,
                     "listed": listed, "arrived": arrived,
                     "steps": statistics.median(steps) if steps else None})
    wall = time.perf_counter() - t0
    listed = [r for r in rows if r["listed"]]
    ours = [r for r in rows if np.mean(r["arrived"]) >= 0.5]
    errs = [abs(r["steps"] - r["paper_steps"]) / r["paper_steps"] for r in listed
            if r["steps"] is not None]
    return {
        "scenario": scenario, "overrides": overrides, "seeds": seeds, "wall_s": round(wall, 1),
        "mae": float(np.mean([abs(np.mean(r["arrived"]) - r["paper"]) for r in listed])),
        "mae_t1": float(np.mean([abs(np.mean(r["arrived"]) - r["paper"]) for r in listed
                                 if r["w2"] < 1])),
        "mae_t2": float(np.mean([abs(np.mean(r["arrived"]) - r["paper"]) for r in listed
                                 if r["w2"] >= 2])),
        "ours_t1": float(np.mean([np.mean(r["arrived"]) for r in listed if r["w2"] < 1])),
        "ours_t2": float(np.mean([np.mean(r["arrived"]) for r in listed if r["w2"] >= 2])),
        "zero_mean": float(np.mean([np.mean(r["arrived"]) for r in rows if not r["listed"]])),
        "recall": sum(1 for r in listed if r in ours) / len(listed),
        "precision": (sum(1 for r in ours if r["listed"]) / len(ours)) if ours else float("nan"),
        "steps_err": float(np.median(errs)) if errs else float("nan"),
        "rows": rows,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/paper/square9_kinematic.yaml"))
    ap.add_argument("--set", action="append", default=[], dest="overrides")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--zeros", type=int, default=40, help="zero cells sampled")
    ap.add_argument("--json", help="append the result as one JSON line to this file")
    ap.add_argument("--search", type=int, default=0, help="random combinations of SEARCH")
    a = ap.parse_args()
    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    if a.search:
        rng = np.random.default_rng(1)
        for _ in range(a.search):
            combo = [f"{k}={v[rng.integers(len(v))]}" for k, v in SEARCH.items()]
            report(a, study(a.scenario, [*a.overrides, *combo], seeds, a.zeros))
    else:
        report(a, study(a.scenario, a.overrides, seeds, a.zeros))


def report(a, r: dict) -> None:
    print(f"{' '.join(r['overrides']) or '(scenario as is)'}: mae {r['mae']:.2f} "
          f"(T1 {r['mae_t1']:.2f}, ours {r['ours_t1']:.2f}; T2 {r['mae_t2']:.2f}, "
          f"ours {r['ours_t2']:.2f}), zeros {r['zero_mean']:.2f}, recall {r['recall']:.2f}, "
          f"precision {r['precision']:.2f}, steps err {r['steps_err']:.3f}, {r['wall_s']} s",
          flush=True)
    if a.json:
        with open(a.json, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
