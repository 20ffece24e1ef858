"""Section 14 of ``swarmphys bench``: how long the command line takes to start.

``swarmphys --help`` and ``swarmphys scenarios`` should feel instant: importing
``swarmphys.cli`` loads neither numba nor pandas nor pydantic's models (the
subcommands import what they need when they run). Each command runs in a fresh
interpreter, alternating with a bare ``python -c pass`` so both meet the same load;
the numbers are medians of the child processes' CPU time (user + system, from
``getrusage``) and of their wall time, and the cost is the command's minus the bare
interpreter's.
"""

from __future__ import annotations

import resource
import statistics
import subprocess
import sys
import time

COMMANDS = {"python": ["-c", "pass"], "--help": ["-m", "swarmphys", "--help"],
            "scenarios": ["-m", "swarmphys", "scenarios"]}
HEAVY = ("numba", "pandas", "pydantic", "scipy", "matplotlib")
TARGET_S = 0.3
"""CPU seconds ``--help`` and ``scenarios`` may cost above a bare interpreter."""


def _child(argv: list[str]) -> tuple[float, float]:
    """(CPU s, wall s) of one ``python ARGV`` run to its end."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, *argv], stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def loaded_by_cli() -> list[str]:
    """The heavy libraries that importing ``swarmphys.cli`` and building its parser
    loads, in a fresh interpreter (none, as it should be)."""
    code = ("import sys, swarmphys.cli as c; c.build_parser(); "
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return out.split()


def startup(quick: bool = False, runs: int | None = None) -> dict:
    runs = runs or (5 if quick else 15)
    cpu: dict[str, list[float]] = {k: [] for k in COMMANDS}
    wall: dict[str, list[float]] = {k: [] for k in COMMANDS}
    for argv in COMMANDS.values():  # once each, not timed: the disk cache warms
        _child(argv)
    for _ in range(runs):
        for name, argv in COMMANDS.items():
            c, w = _child(argv)
            cpu[name].append(c)
            wall[name].append(w)
    med = {k: {"cpu_s": statistics.median(cpu[k]), "wall_s": statistics.median(wall[k])}
           for k in COMMANDS}
    base = med["python"]["cpu_s"]
    for k in ("--help", "scenarios"):
        med[k]["cpu_above_python_s"] = med[k]["cpu_s"] - base
    return {"runs": runs, "median": med, "target_s": TARGET_S, "loaded": loaded_by_cli()}


def format_startup(res: dict | None) -> list[str]:
    if not res:
        return []
    m = res["median"]
    out = ["", f"14. start-up: median of {res['runs']} fresh processes, CPU (wall) seconds; "
               f"cost above `python -c pass` (target ≤ {res['target_s']:.1f} s)"]
    out.append(f"   python -c pass      {m['python']['cpu_s']:.3f} ({m['python']['wall_s']:.3f})")
    for k in ("--help", "scenarios"):
        extra = m[k]["cpu_above_python_s"]
        mark = "ok" if extra <= res["target_s"] else "MISSED"
        out.append(f"   swarmphys {k:<10}{m[k]['cpu_s']:.3f} ({m[k]['wall_s']:.3f})  "
                   f"+{extra:.3f}  {mark}")
    loaded = res["loaded"]
    out.append("   importing swarmphys.cli loads " + (", ".join(loaded) if loaded else
                                                      "none of numba, pandas, pydantic, "
                                                      "scipy, matplotlib"))
    return out
