"""The run report (SPEC §4) and the other files a run writes.

Everything but the fields in :data:`TIMING_FIELDS` is identical for an
identical scenario and seed.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np
import pymunk

from .. import __version__
from ..core.records.events import CATEGORIES
from ..core.swarm.status import Status
from . import files as output

TIMING_FIELDS = ("wall_time_s", "steps_per_second")

METRIC_COLUMNS = [
    "steps", "end_reason", "count", "arrived", "crashed", "failed", "active",
    "first_arrival_step", "last_arrival_step",
    *(f"{c}_{k}" for c in CATEGORIES for k in ("events", "episodes")),
    "collision_events", "collision_episodes", "crash_count", "fault_count",
    "leader_spread_mean", "leader_spread_max", "min_robot_separation", "mean_speed",
    "scenario_hash", "swarmphys_version", "pymunk_version", "wall_time_s"]
"""The columns of :func:`flat_metrics`, in order (a sweep's results table)."""


def build_report(sim) -> dict[str, Any]:
    """The report of a finished (or stopped) run as plain JSON-able data."""
    sc = sim.scenario
    arrivals = sim.arrival_step
    arrived = arrivals[arrivals >= 0]
    counts = sim.collisions.counts()
    status = sim.status
    report = {
        "scenario": sc.name,
        "scenario_hash": sc.digest(),
        "seed": sc.seed,
        "swarmphys_version": __version__,
        "pymunk_version": pymunk.version,
        "weights": sc.weights(),
        "steps": sim.steps,
        "end_reason": sim.end_reason,
        "robots": _robot_counts(status, arrived),
        "arrival_steps": [int(a) if a >= 0 else None for a in arrivals],
        **_arrivals_and_collisions(arrived, counts),
        "crashes": list(sim.crashes),
        "faults": list(sim.faults_applied),
        "leader_spread": sim.metrics.leader_spread.as_dict(),
        "min_robot_separation": _finite_or_none(sim.metrics.min_separation),
        "mean_speed": sim.metrics.mean_speed,
        "substeps_max": sim.max_substeps,
        "lidar": sim.lidar.name,
        "step_path": sim.step_path,
        **_pushed(sim.world),
        "wall_time_s": sim.wall_time,
        "steps_per_second": sim.steps / sim.wall_time if sim.wall_time > 0 else None,
    }
    if sc.grouped:
        report["groups"] = group_reports(sim)
        report["collisions_between_groups"] = dict(sim.collisions.between_groups)
        timing = {k: report.pop(k) for k in TIMING_FIELDS}
        report.update(timing)
    return report


def group_reports(sim) -> dict[str, dict[str, Any]]:
    """Group name → its robots' counts, arrival steps and collisions (events attributed
    to the group of their ``robot``, the lower id of a robot–robot pair), which add
    up over the groups to the report's totals."""
    out = {}
    groups = sim.groups
    for k, name in enumerate(groups.names):
        ids = groups.ids(k)
        status = sim.status[ids.start:ids.stop]
        arrivals = sim.arrival_step[ids.start:ids.stop]
        arrived = arrivals[arrivals >= 0]
        counts = sim.collisions.group_counts(k)
        out[name] = {
            "ids": [ids.start, ids.stop - 1],
            "robots": _robot_counts(status, arrived),
            "weights": sim.scenario.group_view(k).weights(),
            **_arrivals_and_collisions(arrived, counts),
            "crashes": sum(1 for c in sim.crashes if ids.start <= c["robot"] < ids.stop),
            "faults": sum(1 for f in sim.faults_applied if ids.start <= f["robot"] < ids.stop),
        }
    return out


def _pushed(world) -> dict[str, Any]:
    """``pushable``: each pushable obstacle's displacement, end pose and turn (absent
    without pushable obstacles, so older scenarios' reports keep their keys)."""
    if not getattr(world, "pushed", None):
        return {}
    rows = []
    for k, p in world.pushed:
        x, y = p.body.position
        rows.append({"obstacle": f"obstacle:{k}", "displacement": p.displacement,
                     "start": list(p.center), "end": [float(x), float(y)],
                     "rotation": float(p.body.angle)})
    return {"pushable": rows}


def flat_metrics(report: dict[str, Any]) -> dict[str, Any]:
    """One flat row of a report's metrics (for sweep results tables), keyed by
    :data:`METRIC_COLUMNS` in that order. Missing values (no arrival) are None."""
    row: dict[str, Any] = {"steps": report["steps"], "end_reason": report["end_reason"]}
    row.update(report["robots"])
    row["first_arrival_step"] = report["first_arrival_step"]
    row["last_arrival_step"] = report["last_arrival_step"]
    for c in CATEGORIES:
        row[f"{c}_events"] = report["collisions"][c]["events"]
        row[f"{c}_episodes"] = report["collisions"][c]["episodes"]
    row["collision_events"] = report["collisions_total"]["events"]
    row["collision_episodes"] = report["collisions_total"]["episodes"]
    row["crash_count"] = len(report["crashes"])
    row["fault_count"] = len(report["faults"])
    spread = report.get("leader_spread") or {}
    row["leader_spread_mean"] = spread.get("mean")
    row["leader_spread_max"] = spread.get("max")
    row["min_robot_separation"] = report["min_robot_separation"]
    row["mean_speed"] = report["mean_speed"]
    for k in ("scenario_hash", "swarmphys_version", "pymunk_version", "wall_time_s"):
        row[k] = report[k]
    return row


def deterministic_part(report: dict[str, Any]) -> dict[str, Any]:
    """The report without its timing fields (what must repeat bit for bit)."""
    return {k: v for k, v in report.items() if k not in TIMING_FIELDS}


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def atomic_write(path: str | os.PathLike, write, what: str | None = None) -> None:
    """Call ``write(tmp_path)`` and put the file at ``path`` by the rules of
    :mod:`swarmphys.output.files`: a failed write leaves any earlier file untouched."""
    output.write_file(path, write, what)


def write_report(report: dict[str, Any], path: str | os.PathLike,
                 what: str | None = None) -> None:
    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(report, fh, indent=2, allow_nan=False)
            fh.write("\n")

    atomic_write(path, write, what)


def _arrivals_and_collisions(arrived: np.ndarray, counts: dict) -> dict[str, Any]:
    """The report's first and last arrival steps, collision counts per category and their
    totals (SPEC §4), for the swarm or one group, in the report's key order."""
    return {
        "first_arrival_step": int(arrived.min()) if len(arrived) else None,
        "last_arrival_step": int(arrived.max()) if len(arrived) else None,
        "collisions": counts,
        "collisions_total": {
            "events": sum(counts[c]["events"] for c in CATEGORIES),
            "episodes": sum(counts[c]["episodes"] for c in CATEGORIES),
        },
    }


def _robot_counts(status: np.ndarray, arrived: np.ndarray) -> dict[str, int]:
    """The report's ``robots`` block (SPEC §4), for the swarm or one group."""
    return {
        "count": int(len(status)),
        "arrived": int(len(arrived)),
        "crashed": int(np.sum(status == Status.CRASHED)),
        "failed": int(np.sum(status == Status.FAILED)),
        "active": int(np.sum(status == Status.ACTIVE)),
    }
