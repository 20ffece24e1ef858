"""Synthetic sweep results for the tests of ``reproduce``'s tables and figures."""

from __future__ import annotations

import pandas as pd

from swarmphys.experiments.reproduce.paper import W1, W2


def results(rows) -> pd.DataFrame:
    """rows: (w1, w2, seed, arrived, last_arrival_step or None, rr episodes, ro episodes)."""
    return pd.DataFrame([{W1: a, W2: b, "seed": s, "arrived": n, "last_arrival_step": st,
                          "robot_robot_episodes": rr, "robot_obstacle_episodes": ro}
                         for a, b, s, n, st, rr, ro in rows])
