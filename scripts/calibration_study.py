"""A first calibration study: how far one scenario is from the paper's data.

Runs the 39 listed cells of Tables 1 and 2 and a fixed sample of the cells the
tables imply are zeros (:func:`swarmphys.experiments.reproduce.fit.paper_fit_cells`) with a
few seeds, serially (one core), and prints the measures of issue 13's targets
and the loss of ``swarmphys calibrate`` (:mod:`swarmphys.experiments.reproduce.fit`).

    python scripts/calibration_study.py --set behaviors.avoid_collision.gain=0.002
    python scripts/calibration_study.py --scenario scenarios/paper/square9.yaml --seeds 3

``--json FILE`` appends one line per call (overrides, measures, per-cell rows).
``--search N`` evaluates N combinations drawn (fixed generator) from
:data:`SEARCH`, on top of the ``--set`` overrides, one line each.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from swarmphys.experiments.reproduce.fit import evaluate, loss, paper_fit_cells  # noqa: E402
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


def study(scenario: str, overrides: list[str], seeds: list[int], zeros: int) -> dict:
    _, data, _ = read_yaml_file(scenario)
    t0 = time.perf_counter()
    m = evaluate(data, overrides, paper_fit_cells(zeros), seeds)
    rows = m["rows"]
    listed = [r for r in rows if r["listed"]]

    def part(t1: bool, ours: bool) -> float:
        """Table 1's (or 2's) listed cells: our mean arrivals, or mean |ours − paper|."""
        sel = [r for r in listed if (r["w2"] < 1) == t1]
        mean = [np.mean(r["arrived"]) for r in sel]
        return float(np.mean(mean if ours else np.abs(np.subtract(mean,
                                                                  [r["paper"] for r in sel]))))

    return {"scenario": scenario, "overrides": overrides, "seeds": seeds,
            "wall_s": round(time.perf_counter() - t0, 1),
            **{k: m[k] for k in ("mae", "zero_mean", "recall", "precision", "steps_err")},
            "mae_t1": part(True, False), "mae_t2": part(False, False),
            "ours_t1": part(True, True), "ours_t2": part(False, True),
            "loss": loss(m), "claims_holding": m["claims_holding"],
            "claims_decided": m["claims_decided"], "rows": rows}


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
          f"precision {r['precision']:.2f}, steps err {r['steps_err']:.3f}, claims "
          f"{r['claims_holding']}/{r['claims_decided']}, loss {r['loss']:.2f}, {r['wall_s']} s",
          flush=True)
    if a.json:
        with open(a.json, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
