"""Issue 21's fresh-seed targets: keep the per-seed runs as doc assets and write the
guide's generated blocks from them (``tests/experiments/reproduce/test_doc_targets.py``
checks the guide against the assets).

    swarmphys reproduce --calibrated --w1 6,...,10 --w2 2,...,3.5 --seeds 4-8 --out fresh/band
    swarmphys reproduce --calibrated --w1 0.1,...,1 --w2 0.1,...,1 --seeds 4-8 --out fresh/table1
    python scripts/fresh_targets.py fresh/band fresh/table1

writes ``docs/assets/reproduction/fresh/runs_<model>.csv.gz`` and replaces the text
between ``<!-- fresh:NAME -->`` and ``<!-- /fresh:NAME -->`` in
docs/guide/reproduction.md (NAME: targets, table1, table2).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import pandas as pd  # noqa: E402

from swarmphys.experiments.reproduce import targets  # noqa: E402
from swarmphys.experiments.reproduce.pipeline import read_reproduction  # noqa: E402

MODELS = ("kinematic", "rigid")
ASSETS = ROOT / "docs" / "assets" / "reproduction"
GUIDE = ROOT / "docs" / "guide" / "reproduction.md"


def blocks(fresh: dict, summaries: dict) -> dict[str, str]:
    return {"targets": targets.targets_markdown(fresh, summaries),
            "table1": targets.paper_rows_markdown(fresh, 1),
            "table2": targets.paper_rows_markdown(fresh, 2)}


def replace_blocks(text: str, new: dict[str, str], prefix: str = "fresh") -> str:
    for name, body in new.items():
        start, end = f"<!-- {prefix}:{name} -->\n", f"<!-- /{prefix}:{name} -->"
        a = text.index(start) + len(start)
        text = text[:a] + "\n" + body + "\n" + text[text.index(end, a):]
    return text


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", help="reproduce --calibrated output folders")
    args = ap.parse_args(argv)
    out = ASSETS / "fresh"
    out.mkdir(exist_ok=True)
    fresh = {}
    for m in MODELS:
        df = pd.concat([read_reproduction(Path(f) / m / "results.csv") for f in args.folders])
        targets.slim(df).to_csv(out / f"runs_{m}.csv.gz", index=False,
                                compression={"method": "gzip", "mtime": 0})
        fresh[m] = pd.read_csv(out / f"runs_{m}.csv.gz")
    summaries = {m: pd.read_csv(ASSETS / "calibrated" / f"cells_{m}.csv.gz") for m in MODELS}
    GUIDE.write_text(replace_blocks(GUIDE.read_text(encoding="utf-8"),
                                    blocks(fresh, summaries)), encoding="utf-8")


if __name__ == "__main__":
    main()
