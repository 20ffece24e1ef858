"""Issue 21's ablations for docs/guide/reproduction.md, "What physics changes": each
mechanism of :data:`swarmphys.experiments.reproduce.ablations.ABLATIONS` switched off,
on the same cells and fresh seeds 4–8 as the calibrated scenario's fresh-seed assets
(``docs/assets/reproduction/fresh/runs_<model>.csv.gz``), through ``swarmphys.run_batch``.

    python scripts/physics_ablation.py [NAME ...]   # physics/ablation_NAME.csv.gz
    python scripts/physics_ablation.py --doc        # the guide's table

Before the first kinematic ablation it runs the calibrated kinematic scenario itself on
Table 1's cells and checks that it gives the fresh asset's numbers (the asset is
today's code; rigid runs cost ≈ 0.7 s each, so its asset is not rechecked here: the
golden tests pin both scenarios).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

from swarmphys.experiments.reproduce import ablations as ab  # noqa: E402
from swarmphys.experiments.reproduce.paper import W1, W2  # noqa: E402
from swarmphys.experiments.reproduce.pipeline import CALIBRATED  # noqa: E402
from swarmphys.experiments.reproduce.readings_table import run_grid  # noqa: E402

ASSETS = ROOT / "docs" / "assets" / "reproduction"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"
KEY = [W1, W2, "seed"]


def check_fresh(model: str) -> None:
    df, _ = run_grid(dict(CALIBRATED)[model], [], list(ab.TABLE_1_CELLS), ab.SEEDS)
    fresh = ab.cells_of(pd.read_csv(ASSETS / "fresh" / f"runs_{model}.csv.gz"),
                        ab.TABLE_1_CELLS)
    a = df.sort_values(KEY).reset_index(drop=True)
    b = fresh.sort_values(KEY).reset_index(drop=True)
    if not (a["arrived"].to_numpy() == b["arrived"].to_numpy()).all():
        sys.exit(f"the fresh {model} asset is not today's code: rerun fresh_targets.py")
    print(f"fresh {model} asset checked on Table 1's cells", flush=True)


def main(argv=None) -> None:
    import numba

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--doc", action="store_true")
    args = ap.parse_args(argv)
    unknown = sorted(set(args.names) - {a.name for a in ab.ABLATIONS})
    if unknown:
        ap.error(f"unknown ablation {unknown[0]!r}; known: "
                 f"{', '.join(a.name for a in ab.ABLATIONS)}")
    if args.doc:
        from fresh_targets import replace_blocks

        GUIDE.write_text(replace_blocks(GUIDE.read_text(encoding="utf-8"),
                                        {"table": ab.table_markdown(ASSETS)}, "physics"),
                         encoding="utf-8")
        return
    numba.set_num_threads(1)
    checked = set()
    for a in ab.ABLATIONS:
        if args.names and a.name not in args.names:
            continue
        if a.model == "kinematic" and a.model not in checked:
            check_fresh(a.model)
            checked.add(a.model)
        t0 = time.process_time()
        df, general = run_grid(dict(CALIBRATED)[a.model], list(a.overrides), list(a.cells),
                               ab.SEEDS)
        df.sort_values(KEY).to_csv(ASSETS / "physics" / f"ablation_{a.name}.csv.gz",
                                   index=False, compression={"method": "gzip", "mtime": 0})
        print(f"{a.name}: {len(df)} runs, {time.process_time() - t0:.0f} s CPU",
              flush=True)


if __name__ == "__main__":
    main()
