"""The fewest substeps any per-step rule could take and keep ``physics.max_overlap``.

Runs a scenario under the ``speed`` rule and takes, for every step, the fastest
relative normal speed at which a contact began in it (the events' ``normal_speed``):
an impact at u m/s needs ceil(u dt / (max_overlap r)) substeps, however the rule
finds u. The mean of that (at least ``physics.substeps``) over the run is the
substep count a rule with perfect hindsight would pay (docs/notes/performance.md).

    python scripts/contact_speeds.py crowd1000 100
    python scripts/contact_speeds.py crowd10000 30 physics.max_overlap=0.1
"""

from __future__ import annotations

import sys

import numpy as np

from swarmphys import Simulation
from swarmphys.tools.bench import _endless


def main(name: str, steps: int, overrides: list[str]) -> None:
    sc = _endless(name, [*overrides, "physics.substep_rule=speed"])
    sim = Simulation(sc)
    used = []
    while len(used) < steps and sim.step():
        used.append(sim.substeps)
    fastest = np.zeros(sim.steps)
    for e in sim.collisions.events:
        fastest[e.step - 1] = max(fastest[e.step - 1], e.normal_speed)
    r, dt, bound = sc.robots.radius, sc.dt, sc.physics.max_overlap
    needed = np.maximum(sc.physics.substeps, np.ceil(fastest * dt / (bound * r) - 1e-12))
    print(f"{name}, {sim.steps} steps, max_overlap {bound:g}: speed rule {np.mean(used):.2f} "
          f"substeps a step; hindsight {needed.mean():.2f}; fastest contact begin per step: "
          f"median {np.median(fastest):.2f}, 90th percentile {np.percentile(fastest, 90):.2f}, "
          f"max {fastest.max():.2f} m/s")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3:])
