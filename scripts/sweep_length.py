"""Where the steps of the paper's square9 sweep go (docs/sweep-length.md).

For each (w1, w2) it runs square9 to its end, step by step, and records per
step: robot positions, the outcome counters (arrivals, collision events and
episodes by category, crashes) and a digest of the whole body state (robots
and control bodies: position, velocity, angle, angular velocity), then writes
one ``.npz`` per run and a CSV summary.

    python scripts/sweep_length.py --grid strided --out /tmp/len      # 10 × 10, 1.1 apart
    python scripts/sweep_length.py --points 0.1,0.1 5.5,0.3 --out /tmp/len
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


def _state_digest(world) -> bytes:
    """Robots' position, velocity and angular velocity, control bodies' velocity: the
    visible state that matters (a centred circle's angle and, with ``max_bias = 0``,
    a control body's position do not act on the dynamics)."""
    vals = []
    for b, c in zip(world.bodies, world.controls):
        if b.space is None:
            vals.extend((np.nan,) * 7)
        else:
            vals.extend((*b.position, *b.velocity, b.angular_velocity))
            vals.extend(c.velocity if c is not None else (np.nan, np.nan))
    return hashlib.blake2b(np.asarray(vals).tobytes(), digest_size=8).digest()


def outcome(sim) -> tuple[int, ...]:
    """The counters a report's outcome is made of, as one tuple."""
    c = sim.collisions
    return (int(np.sum(sim.arrival_step >= 0)), *c.event_counts.values(), *c.episodes.values(),
            len(sim.crashes))


def characterise(w1: float, w2: float, out: str, extra: list[str] = ()) -> dict:
    from swarmphys import Simulation, load_scenario

    sc = load_scenario(SCENARIO, [f"{W1}={w1}", f"{W2}={w2}", *extra])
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", choices=["strided", "dense"],
                    help="strided: 10 × 10 points 0.1:10:1.1; dense: w1 5.5:10:0.5 × "
                         "w2 0.1, 0.5:5.5:0.5, where runs reach max_steps")
    ap.add_argument("--points", nargs="*", default=[], help="W1,W2 pairs")
    ap.add_argument("--out", required=True)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    points = [tuple(float(v) for v in p.split(",")) for p in args.points]
    if args.grid == "strided":
        axis = [round(0.1 + 1.1 * k, 1) for k in range(10)]
        points += [(a, b) for a in axis for b in axis]
    if args.grid == "dense":
        points += [(round(5.5 + 0.5 * i, 1), w2) for i in range(10)
                   for w2 in [0.1] + [round(0.5 * k, 1) for k in range(1, 12)]]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(characterise, [p[0] for p in points], [p[1] for p in points],
                             [args.out] * len(points)))
    path = os.path.join(args.out, "summary.csv")
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(path)


if __name__ == "__main__":
    main()
