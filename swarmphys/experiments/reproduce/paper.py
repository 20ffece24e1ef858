"""The paper's published numbers and the set-up of its figures, as data.

Transcribed from "Movement Coordination of Swarm Robotic Systems", §5:
Table 1 (w1 ≤ 1, w2 ∈ {0.1, 0.2, 0.3}) and Table 2 (w2 ≥ 2), each row
``(w1, w2, robots that reached the target, total steps to reach the goal)``,
and the curves of Figures 6–9 (which series each figure draws).
"""

from __future__ import annotations

from typing import NamedTuple

W1 = "behaviors.avoid_collision.weight"
"""Results column of the collision-avoidance weight w1 (eq. 4)."""
W2 = "behaviors.move_to_goal.weight"
"""Results column of the goal weight w2 (eq. 4)."""
ROBOTS = 9


class PaperRow(NamedTuple):
    w1: float
    w2: float
    arrived: int
    steps: int


TABLE_1: tuple[PaperRow, ...] = tuple(PaperRow(*r) for r in (
    (0.3, 0.1, 4, 7049), (0.4, 0.1, 3, 7108), (0.5, 0.1, 5, 6051), (0.6, 0.1, 7, 4785),
    (0.7, 0.1, 5, 4657), (0.8, 0.1, 7, 4520), (0.9, 0.1, 6, 4863), (1.0, 0.1, 3, 5071),
    (0.6, 0.2, 6, 2307), (0.7, 0.2, 4, 2450), (0.8, 0.2, 5, 2982), (0.9, 0.2, 5, 2679),
    (1.0, 0.2, 5, 2594),
    (0.8, 0.3, 2, 1525), (0.9, 0.3, 3, 1895), (1.0, 0.3, 4, 1714),
))
"""Table 1: the runs with w1 ≤ 1 in which at least one robot reached the target."""

TABLE_2: tuple[PaperRow, ...] = tuple(PaperRow(*r) for r in (
    (7.8, 2.0, 1, 225), (9.1, 2.0, 1, 220), (9.2, 2.0, 1, 221), (9.5, 2.0, 2, 222),
    (9.8, 2.0, 1, 220), (9.9, 2.0, 2, 216), (10.0, 2.0, 1, 217),
    (9.0, 2.1, 1, 209), (9.1, 2.1, 2, 208), (9.4, 2.1, 2, 209), (9.8, 2.1, 1, 205),
    (9.9, 2.1, 1, 205), (10.0, 2.1, 2, 206),
    (9.3, 2.2, 1, 200), (9.5, 2.2, 2, 197), (9.9, 2.2, 2, 197),
    (8.8, 2.3, 1, 199), (9.3, 2.4, 1, 186),
    (8.6, 2.5, 1, 181), (9.5, 2.5, 1, 180), (9.6, 2.5, 1, 182),
    (9.9, 2.6, 1, 175), (10.0, 2.6, 1, 174),
))
"""Table 2: the runs with w2 ≥ 2 in which at least one robot reached the target."""

TABLE_1_W2 = (0.1, 0.2, 0.3)
"""Table 1 covers w1 ≤ 1 at these w2."""
TABLE_2_MIN_W2 = 2.0
"""Table 2 covers w2 ≥ this."""


class FigureSpec(NamedTuple):
    number: int
    x: str
    """Results column on the x axis."""
    y: str
    """Results column on the y axis (``arrived`` or ``last_arrival_step``)."""
    series: str
    """Results column whose values make the curves."""
    values: tuple[float, ...]
    title: str


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(6, W2, "arrived", W1, (4.0, 6.0, 8.0, 10.0),
               "Robots reaching the goal vs goal weight w2"),
    FigureSpec(7, W2, "last_arrival_step", W1, (4.0, 6.0, 8.0, 10.0),
               "Steps to reach the goal vs goal weight w2"),
    FigureSpec(8, W1, "arrived", W2, (0.1, 0.2, 1.0, 1.5),
               "Robots reaching the goal vs avoidance weight w1"),
    FigureSpec(9, W1, "last_arrival_step", W2, (0.1, 0.2, 1.0, 1.5),
               "Steps to reach the goal vs avoidance weight w1"),
)
"""Figures 6–9 of the paper: what each plots."""
