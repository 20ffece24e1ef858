"""The drive × field-of-view study of docs/guide/reproduction.md (issue 15, item 7).

    python scripts/drive_fov.py --out drive_fov/ [--jobs 1] [--only NAME ...] [--table]

Each variant is a paper scenario (``scenarios/paper/square9*.yaml``, one per drive)
with either the paper's lidar (12 rays all around, world frame) or a 180° front
lidar in the robot's frame (7 rays 30° apart over [−90°, 90°] of the heading,
both edges included: the paper's angular resolution over half the circle).
For each it runs ``swarmphys reproduce --quick`` (9 × 8 weights, seeds 1–3)
into ``--out/<variant>/``, one run at (w1, w2) = (4, 1) with its trajectory,
rendered by ``swarmphys render`` into ``--out/<variant>.gif``, and prints the
verdicts table and the arrival figures the guide quotes. Variants whose
``results.csv`` exists are not run again (delete it to rerun).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "scenarios" / "paper"
HALF = 1.5707963267948966
FRONT = ["robots.lidar.frame=robot", "robots.lidar.rays=7",
         f"robots.lidar.angle_start={-HALF!r}", f"robots.lidar.angle_end={HALF!r}"]
DRIVES = {"holonomic": "square9.yaml", "unicycle": "square9_unicycle.yaml",
          "differential": "square9_differential.yaml"}
FIELDS = {"360": ["robots.lidar.frame=robot"], "180": FRONT}
GIF_CELL = {"behaviors.avoid_collision.weight": 4, "behaviors.move_to_goal.weight": 1}
W1, W2 = "behaviors.avoid_collision.weight", "behaviors.move_to_goal.weight"


def variants() -> dict[str, tuple[Path, list[str]]]:
    """Name → (scenario, overrides). ``holonomic_360`` is the paper's scenario as it is
    (world frame): a holonomic robot's heading stays 0 until a contact, and every
    contact crashes it, so its robot-frame lidar reads the same (checked by
    ``--check-frame``)."""
    out = {f"{d}_{f}": (PAPER / file, sets) for d, file in DRIVES.items()
           for f, sets in FIELDS.items()}
    out["holonomic_360"] = (PAPER / DRIVES["holonomic"], [])
    return out


def check_frame(out: Path, jobs: int) -> bool:
    """The holonomic paper scenario with a robot-frame lidar against the world frame
    on a 3 × 3 sub-grid, 3 seeds: True when every result but the hash and timing
    is the same."""
    grid = ["--param", f"{W1}=1,4,10", "--param", f"{W2}=0.3,1,2", "--seeds", "3",
            "--jobs", str(jobs)]
    paths = {}
    for frame in ("world", "robot"):
        paths[frame] = out / f"frame_{frame}.csv"
        if not paths[frame].exists():
            swarmphys("sweep", str(PAPER / DRIVES["holonomic"]), *grid, "--set",
                      f"robots.lidar.frame={frame}", "--out", str(paths[frame]))
    a, b = (pd.read_csv(paths[f]).drop(columns=["scenario_hash", "wall_time_s"],
                                       errors="ignore") for f in ("world", "robot"))
    keys = [W1, W2, "seed"]
    a, b = a.sort_values(keys).reset_index(drop=True), b.sort_values(keys).reset_index(drop=True)
    same = a.equals(b)
    print(f"robot frame = world frame on {len(a)} holonomic runs: {same}")
    return same


def swarmphys(*args: str) -> None:
    subprocess.run([sys.executable, "-m", "swarmphys", *args], check=True, cwd=ROOT)


def run_variant(name: str, scenario: Path, sets: list[str], out: Path, jobs: int) -> None:
    flags = [a for s in sets for a in ("--set", s)]
    folder = out / name
    if not (folder / "results.csv").exists():
        swarmphys("reproduce", "--quick", "--scenario", str(scenario), *flags,
                  "--jobs", str(jobs), "--out", str(folder), "--quiet")
    gif = out / f"{name}.gif"
    if not gif.exists():
        cell = [a for k, v in GIF_CELL.items() for a in ("--set", f"{k}={v}")]
        traj = out / f"{name}.npz"
        swarmphys("run", str(scenario), "--headless", *flags, *cell, "--trajectory",
                  str(traj), "--report", str(out / f"{name}.report.json"))
        swarmphys("render", str(traj), "-o", str(gif), "--every", "6", "--size", "400",
                  "--fps", "15", "--quiet")


def summary(out: Path, name: str) -> dict | None:
    folder = out / name
    if not (folder / "claims.json").exists():  # not run, or still running
        return None
    df = pd.read_csv(folder / "results.csv")
    claims = {c["number"]: c for c in json.loads((folder / "claims.json").read_text())}
    cells = df.groupby([W1, W2])["arrived"].mean()
    best = cells.idxmax()
    gif = out / f"{name}.report.json"
    at_gif = json.loads(gif.read_text())["robots"]["arrived"] if gif.exists() else None
    return {"variant": name, "runs": len(df),
            "mean_arrived": df["arrived"].mean(),
            "share_with_arrival": (df["arrived"] > 0).mean(),
            "cells_with_arrival": int((cells > 0).sum()), "cells": len(cells),
            "best_cell": best, "best_mean": cells.max(),
            "crashed": df["crashed"].mean(),
            "verdicts": {k: claims[k]["overall"]["holds"] for k in sorted(claims)},
            "on_seeds": {k: claims[k]["seeds_holding"] for k in sorted(claims)},
            "gif_arrived": at_gif}


def _mark(v) -> str:
    return {True: "holds", False: "no", None: "n/t"}[v]


def table(rows: list[dict]) -> str:
    head = ("| variant | mean arrived / 9 | runs with an arrival | cells with an arrival "
            "| best cell (w1, w2): mean | " + " | ".join(f"claim {k}" for k in range(1, 8))
            + " | (4, 1) GIF run |")
    out = [head, "|" + "---|" * 13]
    for r in rows:
        w1, w2 = r["best_cell"]
        out.append(f"| {r['variant']} | {r['mean_arrived']:.2f} | "
                   f"{r['share_with_arrival']:.0%} | {r['cells_with_arrival']}/{r['cells']} | "
                   f"({w1:g}, {w2:g}): {r['best_mean']:.1f} | "
                   + " | ".join(f"{_mark(r['verdicts'][k])} ({r['on_seeds'][k]}/3)"
                                for k in range(1, 8))
                   + f" | {r['gif_arrived']} arrived |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("drive_fov"))
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--only", nargs="*", help="variant names (default: all six)")
    p.add_argument("--table", action="store_true", help="only print the table of what exists")
    p.add_argument("--check-frame", action="store_true",
                   help="also check that the holonomic robot frame reads as the world frame")
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    if a.check_frame:
        check_frame(a.out, a.jobs)
    chosen = {k: v for k, v in variants().items() if not a.only or k in a.only}
    if not a.table:
        for name, (scenario, sets) in chosen.items():
            if scenario.exists():
                run_variant(name, scenario, sets, a.out, a.jobs)
    rows = [r for r in (summary(a.out, n) for n in chosen) if r is not None]
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
