"""The paper's data as swarmphys holds it: the tables, and the cells they imply."""

import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra

from swarmphys.experiments.reproduce.paper import (  # noqa: E402
    GRID,
    TABLE_1,
    TABLE_2,
    in_table_1_region,
    in_table_2_region,
    known_cells,
    listed_cells,
    paper_cell,
    zero_cells,
)


@pytest.mark.parametrize("w1, w2, arrived, steps, source", [
    # Table 1 rows, and its region's unlisted cells (all of w1 ≤ 1)
    (0.3, 0.1, 4, 7049, "table 1"),
    (0.6, 0.1, 7, 4785, "table 1"),
    (1.0, 0.3, 4, 1714, "table 1"),
    (0.3, 0.2, 0, None, "zero: table 1 region"),     # w2 ≤ 0.3 but not listed
    (0.7, 0.3, 0, None, "zero: table 1 region"),
    (0.2, 0.1, 0, None, "zero: table 1 region"),     # "less than 0.3 … not at all"
    (0.1, 1.5, 0, None, "zero: table 1 region"),
    (1.0, 0.4, 0, None, "zero: table 1 region"),
    (1.0, 1.9, 0, None, "zero: table 1 region"),
    (0.5, 2.0, 0, None, "zero: table 1 region"),     # both regions: Table 1's first
    # Table 2 rows, and its region's unlisted cells (all of w2 ≥ 2)
    (7.8, 2.0, 1, 225, "table 2"),
    (9.5, 2.2, 2, 197, "table 2"),
    (10.0, 2.6, 1, 174, "table 2"),
    (7.7, 2.0, 0, None, "zero: table 2 region"),
    (10.0, 2.7, 0, None, "zero: table 2 region"),
    (10.0, 2.8, 0, None, "zero: table 2 region"),    # "w2 > 2.7 … not at all"
    (1.1, 2.0, 0, None, "zero: table 2 region"),
    (5.0, 10.0, 0, None, "zero: table 2 region"),
])
def test_known_cell(w1, w2, arrived, steps, source):
    c = paper_cell(w1, w2)
    assert (c.w1, c.w2, c.arrived, c.steps, c.source) == (w1, w2, arrived, steps, source)


@pytest.mark.parametrize("w1, w2", [
    (1.1, 0.1), (1.1, 1.9), (4.0, 1.0), (10.0, 1.9), (9.9, 0.3),   # outside both regions
    (0.0, 0.1), (0.3, 10.1), (10.1, 2.0),                          # off the grid
    (0.35, 0.1), (0.3, 2.05),                                      # between grid values
])
def test_unknown_cell(w1, w2):
    assert paper_cell(w1, w2) is None


def test_grid_values_are_looked_up_whatever_their_float_arithmetic():
    assert paper_cell(0.1 + 0.2, 0.1) == paper_cell(0.3, 0.1)
    assert paper_cell(0.1 * 78, 2.0).arrived == 1


def test_counts_of_the_regions():
    # Table 1's region: 10 w1 × 100 w2; Table 2's: 100 w1 × 81 w2; overlap 10 × 81
    assert len(GRID) == 100 and GRID[0] == 0.1 and GRID[-1] == 10.0
    assert sum(in_table_1_region(a, b) for a in GRID for b in GRID) == 1000
    assert sum(in_table_2_region(a, b) for a in GRID for b in GRID) == 8100
    assert len(known_cells()) == 1000 + 8100 - 810 == 8290
    assert len(listed_cells()) == len(TABLE_1) + len(TABLE_2) == 16 + 23
    assert len(zero_cells()) == 8290 - 39
    assert all(c.arrived == 0 for c in zero_cells())
    assert all(c.arrived >= 1 and c.steps > 0 for c in listed_cells())


def test_every_table_row_is_a_grid_cell_of_its_region():
    for r in TABLE_1:
        assert r.w1 in GRID and r.w2 in GRID and in_table_1_region(r.w1, r.w2)
        assert paper_cell(r.w1, r.w2).arrived == r.arrived
    for r in TABLE_2:
        assert r.w1 in GRID and r.w2 in GRID and in_table_2_region(r.w1, r.w2)
        assert paper_cell(r.w1, r.w2).steps == r.steps
