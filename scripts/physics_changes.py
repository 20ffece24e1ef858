"""One cell of the paper's grid run in each contact model, drawn side by side: the
figures of docs/guide/reproduction.md, "What physics changes".

For each ``--cell W1,W2`` it runs the calibrated scenario of each model
(``paper/calibrated_<model>``, or ``--scenario MODEL=FILE``) at ``--seed``,
keeps the trajectory, and writes ``cell_<w1>_<w2>.png``
(:func:`swarmphys.experiments.reproduce.figures.paths_figure`); ``--gif`` also
renders each run as ``cell_<w1>_<w2>_<model>.gif`` (``swarmphys render``).

    python scripts/physics_changes.py --cell 0.6,0.1 --cell 9.5,2 --out docs/assets/reproduction
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from swarmphys.experiments.reproduce.paper import W1, W2, paper_cell  # noqa: E402
from swarmphys.experiments.reproduce.pipeline import CALIBRATED, MODELS  # noqa: E402


def run_cell(scenario: str, w1: float, w2: float, seed: int, path: Path):
    from swarmphys.core.records.trajectory import Trajectory, write_trajectory
    from swarmphys.core.simulation import Simulation
    from swarmphys.spec.loading import load_scenario

    sim = Simulation(load_scenario(scenario, [f"{W1}={w1}", f"{W2}={w2}", f"seed={seed}"]),
                     record_trajectory=True)
    sim.run()
    write_trajectory(sim, path)
    return Trajectory(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cell", action="append", required=True, metavar="W1,W2")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--scenario", action="append", default=[], metavar="MODEL=FILE")
    ap.add_argument("--out", required=True)
    ap.add_argument("--gif", action="store_true")
    ap.add_argument("--every", type=int, default=10, help="GIF: draw every N-th step")
    a = ap.parse_args()
    scenarios = dict(CALIBRATED)
    scenarios.update(dict(s.split("=", 1) for s in a.scenario))
    from swarmphys.cli import main as cli
    from swarmphys.experiments.reproduce.figures import paths_figure, save

    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        for text in a.cell:
            w1, w2 = (float(v) for v in text.split(","))
            stem = f"cell_{w1:g}_{w2:g}"
            runs = {m: run_cell(scenarios[m], w1, w2, a.seed, Path(tmp) / f"{stem}_{m}.npz")
                    for m in MODELS}
            known = paper_cell(w1, w2)
            said = ("not in the paper's tables" if known is None else
                    f"paper: {known.arrived} arrived" + (f" in {known.steps} steps"
                                                         if known.steps else ""))
            save(paths_figure(runs, f"(w1, w2) = ({w1:g}, {w2:g}), seed {a.seed}; {said}"),
                 out / f"{stem}.png")
            print(f"wrote {out / stem}.png", flush=True)
            if a.gif:
                for m in MODELS:
                    cli(["render", str(Path(tmp) / f"{stem}_{m}.npz"), "-o",
                         str(out / f"{stem}_{m}.gif"), "--every", str(a.every), "--size",
                         "480", "--quiet"])
                    print(f"wrote {out / stem}_{m}.gif", flush=True)


if __name__ == "__main__":
    main()
