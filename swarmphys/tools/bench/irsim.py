"""Section 8 of ``swarmphys bench`` (extra ``compare``): the perf9 world in IR-SIM and
in swarmphys, timed in one process (:mod:`swarmphys.tools.compare`)."""

from __future__ import annotations

from ...core.simulation import Simulation
from .common import WHOLE_SWARM_STEPS, _endless, _mark, _warm_up, scenario


def irsim_comparison(quick: bool = False) -> dict | None:
    """Section 8: IR-SIM against swarmphys on the perf9 world, with IR-SIM's rigid
    contacts (the same motion) and its default collision mode, in which a robot stops
    at its first contact (None without ``compare``)."""
    from .. import compare

    version = compare.available()
    if version is None:
        return None
    sc = _endless("square9")
    _warm_up(sc, "fast")
    steps, reps = WHOLE_SWARM_STEPS["square9"], (1 if quick else 10)
    kinematic = scenario("square9", ["physics.contacts=kinematic"])
    Simulation(kinematic).run()   # the compiled run's kernels compiled and warm
    return {"irsim": version,
            "rows": compare.side_by_side(sc, steps, reps, ("contact", "stop")),
            "compiled": compare.side_by_side(kinematic, steps, reps, ("contact", "stop"),
                                             whole=True)}


def format_irsim(res: dict | None, t: dict) -> list[str]:
    """Section 8 of the table: IR-SIM against swarmphys on the perf9 world."""
    if res is None:
        return ["", "8. IR-SIM: not measured (pip install 'swarmphys[compare]')"]
    out = ["", f"8. IR-SIM {res['irsim']} / swarmphys, the perf9 world (square9), same commands, "
           f"each in blocks of 140 steps (target ≥ {t['irsim']:.0f}× with contacts; with "
           "stop, IR-SIM's robots halt at their first contact)",
           f"   {'IR-SIM collisions':<18}{'steps':>6}{'swarmphys ms':>13}{'IR-SIM ms':>10}"
           f"{'ratio':>8}{'end gap m':>10}"]
    for r in res["rows"]:
        out.append(f"   {r['collision_mode']:<18}{r['steps']:>6}{r['swarmphys_ms_per_step']:>13.3f}"
                   f"{r['irsim_ms_per_step']:>10.3f}{r['ratio']:>8.1f}{r['largest_end_gap_m']:>10.3f}"
                   + (f"  {_mark(r['ratio'] >= t['irsim'])}" if r["collision_mode"] == "contact"
                      else ""))
    if res.get("compiled"):
        out.append("   perf9 with physics.contacts=kinematic, a whole "
                   f"{WHOLE_SWARM_STEPS['square9']}"
                   f"-step run through the compiled path (target ≥ {t['irsim_compiled']:.0f}×)")
        for r in res["compiled"]:
            out.append(f"   {r['collision_mode']:<18}{r['steps']:>6}"
                       f"{r['swarmphys_ms_per_step']:>13.4f}{r['irsim_ms_per_step']:>10.3f}"
                       f"{r['ratio']:>8.0f}{r['largest_end_gap_m']:>10.3f}  "
                       f"{_mark(r['ratio'] >= t['irsim_compiled'])}")
        for r in res["compiled"]:
            if "kernel_ratio" in r:
                out.append(f"   {'  kernel alone':<18}{r['steps']:>6}"
                           f"{r['kernel_ms_per_step']:>13.4f}{r['irsim_ms_per_step']:>10.3f}"
                           f"{r['kernel_ratio']:>8.0f}  ({r['collision_mode']}: the run "
                           "without its Python set-up and filling)")
    return out
