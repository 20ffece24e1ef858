"""The paper's published numbers and the set-up of its figures, as data.

Transcribed from "Movement Coordination of Swarm Robotic Systems", §5:
Table 1 (w1 ≤ 1, w2 ∈ {0.1, 0.2, 0.3}) and Table 2 (w2 ≥ 2), each row
``(w1, w2, robots that reached the target, total steps to reach the goal)``,
and the curves of Figures 6–9 (which series each figure draws).

The tables are complete lists, so they also say where nobody arrived: see
:func:`known_cells`.
"""

from __future__ import annotations

from functools import cache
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

TABLE_1_MEAN: float = sum(r.arrived for r in TABLE_1) / len(TABLE_1)
"""Table 1's mean arrivals, 74 / 16 = 4.625 robots (printed 4.62): the targets' "within
1.0" is measured from this one value."""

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


# --- the cells whose paper value is known, zeros included --------------------------------

GRID: tuple[float, ...] = tuple(k / 10 for k in range(1, 101))
"""The paper's grid of each weight: 0.1 … 10 in steps of 0.1 (§5), 100 values."""
TABLE_1_MAX_W1 = 1.0
"""Table 1 lists every run with w1 ≤ this in which a robot arrived."""


class KnownCell(NamedTuple):
    """A grid cell whose outcome the paper gives, listed or implied."""

    w1: float
    w2: float
    arrived: int
    """Robots that reached the target (0 for an implied zero)."""
    steps: int | None
    """Total steps to reach the goal; None where nobody arrived."""
    source: str
    """``"table 1"`` or ``"table 2"`` (a listed row), ``"zero: table 1 region"`` or
    ``"zero: table 2 region"`` (an unlisted cell of a complete table)."""


def _tenths(w: float) -> int:
    return round(w * 10)


def in_table_1_region(w1: float, w2: float) -> bool:
    """Table 1's region, w1 ≤ 1 at every w2 of the grid."""
    return _tenths(w1) <= _tenths(TABLE_1_MAX_W1)


def in_table_2_region(w1: float, w2: float) -> bool:
    """Table 2's region, w2 ≥ 2 at every w1 of the grid."""
    return _tenths(w2) >= _tenths(TABLE_2_MIN_W2)


@cache
def known_cells() -> dict[tuple[float, float], KnownCell]:
    """(w1, w2) → :class:`KnownCell` for every grid cell whose paper value is known.

    Both tables are complete lists of a region: Table 1 is titled "values w1 ≤ 1
    in which at least one robot reaches the target", Table 2 "values w2 > 2 in
    which at least one robot reaches the target". So every cell of a region that
    its table does not list had no arrival:

    - Table 1's region is w1 ≤ 1 at *every* w2 (its rows only reach w2 = 0.3,
      so above that nobody arrived, and the 8 unlisted cells with w1 = 0.3 … 1,
      w2 ≤ 0.3, e.g. (0.3, 0.2), are zeros too): 1 000 cells, 16 listed.
    - Table 2's region is w2 ≥ 2 at every w1: 8 100 cells, 23 listed. Its title
      says "w2 > 2" but it lists rows at w2 = 2, as Table 1's "w1 ≤ 1" lists
      rows at w1 = 1; we read it as w2 ≥ 2.

    The text agrees: "for a value less than 0.3 [of w1] the robots do not reach
    the target at all" (w1 ≤ 0.2, inside Table 1's region) and "for a value
    w2 > 2.7 the robots do not reach the target at all" (inside Table 2's).
    The regions overlap in 810 cells (w1 ≤ 1, w2 ≥ 2), none listed. In all,
    8 290 of the 10 000 cells are known: 39 listed, 8 251 zeros. Keys are the
    grid's floats (``k / 10``); look cells up with :func:`paper_cell`.
    """
    listed = {(r.w1, r.w2): KnownCell(r.w1, r.w2, r.arrived, r.steps, "table 1")
              for r in TABLE_1}
    listed.update({(r.w1, r.w2): KnownCell(r.w1, r.w2, r.arrived, r.steps, "table 2")
                   for r in TABLE_2})
    out: dict[tuple[float, float], KnownCell] = {}
    for w1 in GRID:
        for w2 in GRID:
            if (w1, w2) in listed:
                out[(w1, w2)] = listed[(w1, w2)]
            elif in_table_1_region(w1, w2) or in_table_2_region(w1, w2):
                region = 1 if in_table_1_region(w1, w2) else 2
                out[(w1, w2)] = KnownCell(w1, w2, 0, None, f"zero: table {region} region")
    return out


def paper_cell(w1: float, w2: float) -> KnownCell | None:
    """The paper's outcome at (w1, w2), or None where the paper does not say
    (outside both tables' regions, or not a grid cell). Weights within 1e-9 of a
    grid value (``0.1 + 0.2``) are that value."""
    if any(abs(w * 10 - _tenths(w)) > 1e-8 for w in (w1, w2)):
        return None
    return known_cells().get((_tenths(w1) / 10, _tenths(w2) / 10))


def listed_cells() -> list[KnownCell]:
    """The 39 rows of Tables 1 and 2, as cells."""
    return [c for c in known_cells().values() if c.steps is not None]


def zero_cells() -> list[KnownCell]:
    """The 8 251 unlisted cells of the two regions: no robot arrived."""
    return [c for c in known_cells().values() if c.steps is None]
