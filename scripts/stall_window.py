"""What a different stall rule would have done to recorded runs (docs/notes/sweep-length.md).

Reads the ``run_*.npz`` files of ``scripts/sweep_length.py`` and, for each
(stall.steps, stall.distance), finds the step at which the stall rule of SPEC
§1.8 (no active robot moved more than ``distance`` over the last ``steps``
steps) would first have ended each run, and compares the outcome counters at
that step (arrivals, collision events and episodes by category, crashes) with
those at the run's real end.

    python scripts/stall_window.py /tmp/len_s --windows 25 50 100 200 300 400 450 500
"""

from __future__ import annotations

import argparse
import glob
import os

import numpy as np


def first_stall(positions: np.ndarray, window: int, distance: float) -> int | None:
    """First step k ≥ window at which every robot still in the world at k moved at most
    ``distance`` since step k - window; None if none before the end of the record."""
    for k in range(window, len(positions) - 1):
        now, before = positions[k], positions[k - window]
        here = ~np.isnan(now[:, 0])
        if not here.any():
            return None
        moved = np.hypot(*(now[here] - before[here]).T)
        if np.all(moved <= distance):
            return k
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--windows", type=int, nargs="+", default=[25, 50, 100, 200, 300, 500])
    ap.add_argument("--distances", type=float, nargs="+", default=[0.01])
    ap.add_argument("--max-steps", type=int, nargs="*", default=[1000, 2000, 5000],
                    help="also: what a lower max_steps would change")
    ap.add_argument("--arrivals-only", action="store_true",
                    help="compare only the arrivals (the paper's two metrics), not collisions")
    args = ap.parse_args()
    files = sorted(f for d in args.dirs for f in glob.glob(os.path.join(d, "run_*.npz")))
    runs = [dict(np.load(f)) for f in files]
    if args.arrivals_only:
        for r in runs:
            r["counts"] = r["counts"][:, :1]
    total = sum(len(r["positions"]) - 1 for r in runs)
    print(f"{len(runs)} runs, {total} steps")
    print("max_steps  ended_earlier  changed_outcome  steps_after")
    for m in args.max_steps:
        ends = [min(len(r["counts"]) - 1, m) for r in runs]
        earlier = sum(len(r["counts"]) - 1 > m for r in runs)
        changed = sum(bool(np.any(r["counts"][k] != r["counts"][-1])) for r, k in zip(runs, ends))
        print(f"{m:9d}  {earlier:13d}  {changed:15d}  {sum(ends):11d}")
    print("steps  distance  ended_earlier  changed_outcome  steps_after  saved_steps  changed")
    for dist in args.distances:
        for w in args.windows:
            earlier = changed = 0
            new_total = 0
            bad = []
            for f, r in zip(files, runs):
                pos, counts = r["positions"], r["counts"]
                end = len(pos) - 1
                k = first_stall(pos, w, dist)
                if k is not None and k < end:
                    earlier += 1
                    new_total += k
                    if np.any(counts[k] != counts[-1]):
                        changed += 1
                        bad.append(os.path.basename(f)[4:-4])
                else:
                    new_total += end
            print(f"{w:5d}  {dist:8.3f}  {earlier:13d}  {changed:15d}  {new_total:11d}  "
                  f"{total - new_total:11d}  {' '.join(bad[:8])}{' ...' if len(bad) > 8 else ''}")


if __name__ == "__main__":
    main()
