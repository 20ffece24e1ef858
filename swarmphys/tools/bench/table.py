"""The formatting of ``swarmphys bench``: the table (sections 1–5 here, the others
through their own section's formatter), the JSON form and the scaling plot."""

from __future__ import annotations

import math

import numpy as np

from ...output import files as output
from ..startup import format_startup
from .common import _mark
from .compiled import format_compiled
from .envs import format_envs
from .irsim import format_irsim
from .maps import format_map
from .small_swarm import format_floor, format_small
from .steered import format_drives
from .substeps import format_rules
from .vector import format_vector


def format_table(res: dict) -> str:
    t = res["targets"]
    out = [f"swarmphys {res['swarmphys']}, pymunk {res['pymunk']}, Python {res['python']} "
           f"({res['machine']}); CPU time of one thread" + (", --quick" if res["quick"] else ""),
           "", "1. overhead: swarmphys step (segment lidar) / bare engine "
           f"(target ≤ {t['overhead']:.2f}); last column: the same with the default fast lidar",
           f"   {'scenario':<11}{'robots':>7}{'steps':>6}{'ms/step':>9}{'bare ms':>9}"
           f"{'ratio':>7}  sync{'':8}{'fast':>6}"]
    for r, f in zip(res["overhead"], res["fast"]):
        out.append(f"   {r['scenario']:<11}{r['robots']:>7}{r['steps']:>6}{r['ms_per_step']:>9.3f}"
                   f"{r['bare_ms_per_step']:>9.3f}{r['ratio']:>7.2f}  {r['in_sync']!s:<5} "
                   f"{_mark(r['ratio'] <= t['overhead']):<7}{f['ratio']:>6.2f}")
    out += ["", f"2. fast lidar: bare engine / swarmphys step (target ≥ {t['fast_speedup']:.0f} "
            "on square9); same trajectory as the segment lidar",
            f"   {'scenario':<11}{'robots':>7}{'ms/step':>9}{'bare ms':>9}{'speedup':>8}  same"]
    for r in res["fast"]:
        sp = 1 / r["ratio"]
        mark = _mark(sp >= t["fast_speedup"]) if r["scenario"] == "square9" else ""
        out.append(f"   {r['scenario']:<11}{r['robots']:>7}{r['ms_per_step']:>9.3f}"
                   f"{r['bare_ms_per_step']:>9.3f}{sp:>8.2f}  {r['same_trajectory_as_segment']}"
                   f"  {mark}")
    out += ["", "3. scale (fast lidar, one core)"]
    for r, key in zip(res["scale"], ("steps_per_s_1000", "steps_per_s_10000")):
        out.append(f"   {r['scenario']:<11}{r['robots']:>7} robots {r['steps_per_second']:>8.1f} "
                   f"steps/s (target ≥ {t[key]:.0f})  {_mark(r['steps_per_second'] >= t[key])}"
                   f"   max_overlap {r['max_overlap']:g}, {r['mean_substeps']:.1f} substeps")
    if len(res["scale"]) > 2:
        r = res["scale"][2]
        out.append(f"   {r['scenario']:<11}{r['robots']:>7} robots {r['steps_per_second']:>8.1f} "
                   f"steps/s with the default max_overlap {r['max_overlap']:g}, "
                   f"{r['mean_substeps']:.1f} substeps")
    big = res["scale"][1]
    out.append(f"   peak memory with 10,000 robots: {big['peak_rss_mb']:.0f} MB "
               f"(target < {t['memory_mb_10000']:.0f})  "
               f"{_mark(big['peak_rss_mb'] < t['memory_mb_10000'])}")
    s = res["sweep"]
    how = (f"extrapolated from {s['runs']} random grid points" if s["extrapolated"]
           else "all 10,000 runs")
    out += ["", f"4. paper's sweep, 10,000 runs of square9, {s['jobs']} processes ({how})",
            f"   mean {s['mean_steps']:.0f} steps and {s['mean_cpu_ms_per_run']:.0f} ms CPU per run"
            f" (≤ 60 needed); end reasons {s['end_reasons']}",
            f"   estimate {s['estimated_minutes_cpu']:.1f} min from CPU time, "
            f"{s['estimated_minutes_wall']:.1f} min from wall time "
            f"(target ≤ {t['sweep_minutes']:.0f})  "
            f"{_mark(s['estimated_minutes_cpu'] <= t['sweep_minutes'])}"]
    g = res["scaling"]
    out += ["", "5. step time against robot count (fast lidar)",
            "   " + "  ".join(f"{r['robots']}: {r['ms_per_step']:.3g} ms" for r in g["rows"]),
            f"   log–log slope {g['slope']:.2f} over all counts"
            + (f", {g['slope_from_100']:.2f} from 100 robots up" if g["slope_from_100"] else ""),
            ""]
    out += format_rules(res.get("rules", []), t)
    out += format_envs(res.get("envs"), t)
    out += format_irsim(res.get("irsim"), t)
    out += format_small(res.get("small"))
    out += format_floor(res.get("small_floor"), t)
    out += format_map(res.get("map"), t)
    out += format_drives(res.get("drives", []), t)
    out += format_compiled(res.get("compiled"), t)
    out += format_vector(res.get("vector"), t)
    out += format_startup(res.get("startup"))
    out += ["", "phase shares of a step (lidar / controller / physics / bookkeeping)"]
    for r in res["overhead"] + res["fast"] + res["scale"] + res.get("drives", []):
        p = r["phase_share"]
        out.append(f"   {r['scenario']:<11}{r['lidar']:<8} {p['lidar']:>4.0%} "
                   f"{p['controller']:>4.0%} {p['physics']:>4.0%} {p['bookkeeping']:>4.0%}")
    return "\n".join(out)


def plot_scaling(growth: dict, path: str, what: str | None = None) -> None:
    """Write the log–log plot of step time against robot count (needs matplotlib)."""
    try:
        import matplotlib
    except ImportError:
        raise SystemExit("the plot needs matplotlib: pip install 'swarmphys[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = np.array([r["robots"] for r in growth["rows"]], float)
    t = np.array([r["ms_per_step"] for r in growth["rows"]])
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.loglog(n, t, "o-", label="swarmphys step (fast lidar)")
    ref = t[-1] * n / n[-1]
    ax.loglog(n, ref, "--", color="grey", label="slope 1 (linear)")
    ax.set_xlabel("robots")
    ax.set_ylabel("CPU time per step (ms)")
    ax.set_title(f"measured slope {growth['slope']:.2f}"
                 + (f" ({growth['slope_from_100']:.2f} from 100 up)"
                    if growth["slope_from_100"] else ""))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    try:
        output.write_file(path, lambda tmp: fig.savefig(tmp, dpi=120), what)
    finally:
        plt.close(fig)


def json_ready(res: dict) -> dict:
    """``res`` with numpy scalars turned into plain floats."""
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list):
            return [clean(x) for x in v]
        if isinstance(v, (np.floating, np.integer)):
            return v.item()
        if isinstance(v, float) and not math.isfinite(v):
            return None
        return v
    return clean(res)
