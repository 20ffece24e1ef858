"""The paper's tables side by side with ours (``reproduce``'s tables), on a small
synthetic results table."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("matplotlib")  # experiments.reproduce draws figures: the reproduce extra

from reproduce_helpers import results  # noqa: E402

from swarmphys.experiments.reproduce import tables  # noqa: E402
from swarmphys.experiments.reproduce.paper import TABLE_1, TABLE_2  # noqa: E402

SMALL = results([
    (0.3, 0.1, 1, 4, 7000, 0, 1), (0.3, 0.1, 2, 2, 7100, 0, 3),   # a paper row
    (0.2, 0.1, 1, 1, 8000, 0, 0), (0.2, 0.1, 2, 0, None, 0, 0),   # ours only
    (0.5, 0.2, 1, 0, None, 0, 0), (0.5, 0.2, 2, 0, None, 0, 0),   # nobody: not listed
    (9.5, 2.0, 1, 3, 230, 2, 0), (9.5, 2.0, 2, 1, 250, 4, 0),     # a Table 2 row
    (1.0, 3.0, 1, 1, 150, 1, 1), (1.0, 3.0, 2, 0, None, 1, 1),    # ours only, Table 2
])


def test_table_1_rows_and_numbers():
    t = tables.paper_table(SMALL, 1)
    assert len(t) == len(TABLE_1) + 1
    row = t[(t.w1 == 0.3) & (t.w2 == 0.1)].iloc[0]
    assert (row.paper_arrived, row.paper_steps) == (4, 7049)
    assert row.arrived_mean == 3.0 and row.arrived_sd == pytest.approx(math.sqrt(2))
    assert (row.seeds_arrived, row.seeds, row.steps_median) == (2, 2, 7050)
    extra = t[(t.w1 == 0.2) & (t.w2 == 0.1)].iloc[0]
    assert extra.paper_arrived == 0 and math.isnan(extra.paper_steps)
    assert (extra.arrived_mean, extra.seeds_arrived, extra.steps_median) == (0.5, 1, 8000)
    assert not ((t.w1 == 0.5) & (t.w2 == 0.2)).any() or \
        t[(t.w1 == 0.5) & (t.w2 == 0.2)].paper_arrived.iloc[0] == 0
    not_run = t[(t.w1 == 0.4) & (t.w2 == 0.1)].iloc[0]
    assert not_run.paper_arrived == 3 and math.isnan(not_run.seeds)
    assert list(t.w2) == sorted(t.w2)


def test_table_markdown_lines():
    md = tables.table_markdown(tables.paper_table(SMALL, 1), 1)
    assert "| 0.3 | 0.1 | 4 | 7049 | 3.00 ± 1.41 | 2/2 | 7050 |" in md
    assert "| 0.2 | 0.1 | 0 | – | 0.50 ± 0.71 | 1/2 | 8000 |" in md
    assert "| 0.4 | 0.1 | 3 | 7108 | not run | – | – |" in md
    assert md.count("\n| ") == len(TABLE_1) + 1 + 1  # rows + header
    t2 = tables.paper_table(SMALL, 2)
    assert len(t2) == len(TABLE_2) + 1
    md2 = tables.table_markdown(t2, 2)
    assert "| 9.5 | 2 | 2 | 222 | 2.00 ± 1.41 | 2/2 | 240 |" in md2
    assert "| 1 | 3 | 0 | – | 0.50 ± 0.71 | 1/2 | 150 |" in md2
    assert "On the 1 paper row(s) we ran: paper mean 2.00 robots, ours 2.00" in md2
