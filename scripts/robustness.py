"""The sweeps and plots of docs/guide/robustness.md.

    python scripts/robustness.py --out robustness/ [--seeds 5] [--jobs 2]

1. scenarios/leader_failure/{physical,virtual}.yaml: the leader (robot 4)
   fails at step 0, 25, …, 300; robots arrived per kind of leader.
2. both without the fault: communication range × message loss.

Runs ``swarmphys sweep`` (results CSVs in --out), then writes two PNGs
(matplotlib) and prints the tables docs/guide/robustness.md quotes.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
SCEN = ROOT / "scenarios" / "leader_failure"
FAULT_STEPS = "0,25,50,75,100,150,200,300"
RANGES = "0.3,0.5,1.0,2.0,null"
LOSSES = "0.0,0.25,0.5,0.75,0.9"


def sweep(scenario: Path, out: Path, seeds: int, jobs: int, *args: str) -> pd.DataFrame:
    if not out.exists():
        subprocess.run([sys.executable, "-m", "swarmphys", "sweep", str(scenario), *args,
                        "--seeds", str(seeds), "--jobs", str(jobs), "--out", str(out)],
                       check=True)
    return pd.read_csv(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, default=Path("robustness"))
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--figures", type=Path, default=ROOT / "docs" / "assets")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    leader = {}
    for kind in ("physical", "virtual"):
        df = sweep(SCEN / f"{kind}.yaml", args.out / f"leader_{kind}.csv", args.seeds,
                   args.jobs, "--param", f"faults.0.step={FAULT_STEPS}")
        leader[kind] = df.groupby("faults.0.step")["arrived"].agg(["mean", "min", "max"])
    table = pd.concat(leader, axis=1)
    print("robots arrived (of 9) by fault step, mean [min, max] over seeds")
    print(table.round(2).to_string())

    fig, ax = plt.subplots(figsize=(6, 3.6))
    for kind, t in leader.items():
        ax.plot(t.index, t["mean"], marker="o", label=f"{kind} leader")
        ax.fill_between(t.index, t["min"], t["max"], alpha=0.2)
    ax.set_xlabel("step at which robot 4 (the physical leader) fails")
    ax.set_ylabel("robots arrived (of 9)")
    ax.set_title(f"Leader failure: mean and range over {args.seeds} seeds")
    ax.set_ylim(-0.3, 9.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.figures / "robustness_leader.png", dpi=120)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, kind in zip(axes, ("virtual", "physical")):
        comm = sweep(SCEN / f"{kind}.yaml", args.out / f"communication_{kind}.csv", args.seeds,
                     args.jobs, "--set", "faults=[]", "--param", f"communication.range={RANGES}",
                     "--param", f"communication.loss={LOSSES}")
        comm["range"] = comm["communication.range"].astype(object).where(
            comm["communication.range"].notna(), "none").astype(str)
        grid = comm.pivot_table(index="range", columns="communication.loss", values="arrived",
                                aggfunc="mean")
        spread = comm.pivot_table(index="range", columns="communication.loss",
                                  values="leader_spread_mean", aggfunc="mean")
        print(f"\n{kind} leader, no fault: robots arrived (of 9), mean over seeds; "
              "rows range (m), columns loss")
        print(grid.round(2).to_string())
        print(f"\n{kind} leader: mean leader spread (m)")
        print(spread.round(3).to_string())
        for rng, row in grid.iterrows():
            ax.plot(row.index, row.values, marker="o", label=f"range {rng}")
        ax.set_xlabel("message loss probability")
        ax.set_title(f"{kind} leader, no fault ({args.seeds} seeds)")
    axes[0].set_ylabel("robots arrived (of 9)")
    axes[0].set_ylim(-0.3, 9.3)
    axes[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.figures / "robustness_communication.png", dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main())
