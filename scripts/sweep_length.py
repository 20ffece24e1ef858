"""Where the steps of the paper's square9 sweep go (docs/notes/sweep-length.md).

For each (w1, w2) it runs square9 to its end, step by step, and records per
step: robot positions, the outcome counters (arrivals, collision events and
episodes by category, crashes) and a digest of the whole body state (robots
and control bodies: position, velocity, angle, angular velocity), then writes
one ``.npz`` per run and a CSV summary.

    python scripts/sweep_length.py --grid strided --out /tmp/len      # 10 × 10, 1.1 apart
    python scripts/sweep_length.py --grid dense --out /tmp/len_d       # where runs reach max_steps
    python scripts/sweep_length.py --random 200 --out /tmp/len_r      # 200 random grid points
    python scripts/sweep_length.py --points 0.1,0.1 5.5,0.3 --out /tmp/len
    python scripts/sweep_length.py --summarize /tmp/len /tmp/len_d
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np

W1, W2 = "behaviors.avoid_collision.weight", "behaviors.move_to_goal.weight"
SCENARIO = os.path.join(os.path.dirname(__file__), "..", "scenarios", "square9.yaml")


FULL_STATE = False
"""Also digest what pymunk does not show: each pivot joint's accumulated impulse (the
solver's warm start, read from Chipmunk's private ``cpPivotJoint`` at byte 200, checked
against ``Constraint.impulse``) and the number of arbiters (contacts, cached ones too)."""


def _joint_impulse(joint) -> tuple[float, float]:
    from pymunk._chipmunk import ffi

    raw = ffi.cast("double *", joint._constraint)
    jx, jy = raw[25], raw[26]
    assert abs(np.hypot(jx, jy) - joint.impulse) <= 1e-12 * max(1.0, joint.impulse), (
        "cpPivotJoint layout differs")
    return jx, jy


def _contacts(body) -> int:
    found: list[int] = []
    body.each_arbiter(lambda arb: found.append(1))
    return len(found)


def _state_digest(world) -> bytes:
    """Robots' position, velocity and angular velocity, control bodies' velocity: the
    visible state that matters (a centred circle's angle and, with ``max_bias = 0``,
    a control body's position do not act on the dynamics)."""
    vals = []
    for b, c, j in zip(world.bodies, world.controls, world.joints):
        if b.space is None:
            vals.extend((np.nan,) * (10 if FULL_STATE else 7))
        else:
            vals.extend((*b.position, *b.velocity, b.angular_velocity))
            vals.extend(c.velocity if c is not None else (np.nan, np.nan))
            if FULL_STATE:
                vals.extend((*(_joint_impulse(j) if j is not None else (np.nan, np.nan)),
                             _contacts(b)))
    return hashlib.blake2b(np.asarray(vals).tobytes(), digest_size=8).digest()


def outcome(sim) -> tuple[int, ...]:
    """The counters a report's outcome is made of, as one tuple."""
    c = sim.collisions
    return (int(np.sum(sim.arrival_step >= 0)), *c.event_counts.values(), *c.episodes.values(),
            len(sim.crashes))


def characterise(w1: float, w2: float, out: str, full_state: bool = False) -> dict:
    from swarmphys import Simulation, load_scenario

    global FULL_STATE
    FULL_STATE = full_state

    sc = load_scenario(SCENARIO, [f"{W1}={w1}", f"{W2}={w2}"])
    sim = Simulation(sc)
    pos, counts, digests = [sim.positions.copy()], [outcome(sim)], [_state_digest(sim.world)]
    while sim.step():
        pos.append(sim.positions.copy())
        counts.append(outcome(sim))
        digests.append(_state_digest(sim.world))
    if len(pos) == sim.steps:  # the final step returned False before being appended
        pos.append(sim.positions.copy())
        counts.append(outcome(sim))
        digests.append(_state_digest(sim.world))
    counts = np.asarray(counts)
    changed = np.flatnonzero(np.any(counts[1:] != counts[:-1], axis=1)) + 1
    settled = int(changed[-1]) if len(changed) else 0
    # the first step whose body state repeats an earlier one exactly
    seen: dict[bytes, int] = {}
    repeat_at = repeat_period = None
    for k, d in enumerate(digests):
        if d in seen:
            repeat_at, repeat_period = k, k - seen[d]
            break
        seen[d] = k
    arr = sim.arrival_step
    row = {"w1": w1, "w2": w2, "steps": sim.steps, "end_reason": sim.end_reason,
           "arrived": int(np.sum(arr >= 0)),
           "last_arrival": int(arr.max()) if np.any(arr >= 0) else "",
           "outcome_final_step": settled,
           "events": int(sum(sim.collisions.event_counts.values())),
           "episodes": int(sum(sim.collisions.episodes.values())),
           "repeat_step": "" if repeat_at is None else repeat_at,
           "repeat_period": "" if repeat_period is None else repeat_period}
    np.savez_compressed(os.path.join(out, f"run_{w1}_{w2}.npz"), positions=np.stack(pos),
                        counts=counts, arrival_step=arr,
                        digests=np.frombuffer(b"".join(digests), dtype=np.uint64))
    return row


def summarize(folder: str) -> None:
    """Steps by end reason, the steps after the outcome's last change, exact repeats."""
    import pandas as pd

    d = pd.read_csv(os.path.join(folder, "summary.csv"))
    d["after"] = d.steps - d.outcome_final_step
    total = d.steps.sum()
    print(f"{folder}: {len(d)} runs, {total} steps (mean {d.steps.mean():.0f}, "
          f"standard error {d.steps.std() / len(d) ** 0.5:.0f}); "
          f"{d.after.sum()} ({100 * d.after.sum() / total:.1f} %) after the outcome's last change")
    for reason, g in d.groupby("end_reason"):
        live = int(np.sum(g.outcome_final_step >= g.steps - 5))
        print(f"  {reason:10s} {len(g):4d} runs  {g.steps.sum():7d} steps  "
              f"{g.after.sum():7d} after the last change  {live:3d} runs changing in their "
              f"last 5 steps")
    rep = d[d.repeat_step.notna() & (d.repeat_step < d.steps)]
    print(f"  exact state repeats: {len(rep)} runs, first at steps "
          f"{', '.join(str(int(k)) for k in rep.repeat_step)} (periods "
          f"{', '.join(str(int(k)) for k in rep.repeat_period)}); ending there saves "
          f"{int((rep.steps - rep.repeat_step).sum())} steps "
          f"({100 * (rep.steps - rep.repeat_step).sum() / total:.1f} %)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--summarize", nargs="+", metavar="DIR",
                    help="print the steps of earlier --out folders and exit")
    ap.add_argument("--grid", choices=["strided", "dense"],
                    help="strided: 10 × 10 points 0.1:10:1.1; dense: w1 5.5:10:0.5 × "
                         "w2 0.1, 0.5:5.5:0.5, where runs reach max_steps")
    ap.add_argument("--points", nargs="*", default=[], help="W1,W2 pairs")
    ap.add_argument("--random", type=int, default=0, metavar="N",
                    help="N grid points drawn without replacement (seed 0)")
    ap.add_argument("--out")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--full-state", action="store_true",
                    help="digest the solver's warm start and the contacts too (FULL_STATE)")
    args = ap.parse_args()
    if args.summarize:
        for folder in args.summarize:
            summarize(folder)
        return
    if not args.out:
        ap.error("--out is required")
    os.makedirs(args.out, exist_ok=True)
    points = [tuple(float(v) for v in p.split(",")) for p in args.points]
    if args.grid == "strided":
        axis = [round(0.1 + 1.1 * k, 1) for k in range(10)]
        points += [(a, b) for a in axis for b in axis]
    if args.random:
        pick = np.random.default_rng(0).choice(10_000, size=args.random, replace=False)
        points += [(round(0.1 * (1 + k // 100), 1), round(0.1 * (1 + k % 100), 1))
                   for k in sorted(pick)]
    if args.grid == "dense":
        points += [(round(5.5 + 0.5 * i, 1), w2) for i in range(10)
                   for w2 in [0.1] + [round(0.5 * k, 1) for k in range(1, 12)]]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(characterise, [p[0] for p in points], [p[1] for p in points],
                             [args.out] * len(points), [args.full_state] * len(points)))
    path = os.path.join(args.out, "summary.csv")
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(path)


if __name__ == "__main__":
    main()
