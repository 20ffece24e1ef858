"""Reproduction of the paper's experiment: its numbers as data (:mod:`.paper`),
its tables (:mod:`.tables`), figures (:mod:`.figures`) and claims
(:mod:`.claims`) computed from a results table, and the pipeline behind
``swarmphys reproduce`` (:mod:`.pipeline`). Needs pandas and matplotlib
(``pip install 'swarmphys[reproduce]'``)."""

from .claims import CLAIMS, check_claims, verdicts_markdown, verdicts_text
from .paper import KnownCell, known_cells, listed_cells, paper_cell, zero_cells
from .pipeline import PAPER_SCENARIO, read_reproduction, reproduce, sensitivity, write_outputs

read_results = read_reproduction
"""The former name of :func:`read_reproduction`, kept because docs before issue 25 used it;
not :func:`swarmphys.experiments.sweep.read_results`, the general reader (which keeps
failed runs and reads any sweep)."""

__all__ = ["CLAIMS", "PAPER_SCENARIO", "KnownCell", "check_claims", "known_cells",
           "listed_cells", "paper_cell", "read_reproduction", "reproduce", "sensitivity",
           "verdicts_markdown", "verdicts_text", "write_outputs", "zero_cells"]
