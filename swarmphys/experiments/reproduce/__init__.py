"""Reproduction of the paper's experiment: its numbers as data (:mod:`.paper`),
its tables (:mod:`.tables`), figures (:mod:`.figures`) and claims
(:mod:`.claims`) computed from a results table, and the pipeline behind
``swarmphys reproduce`` (:mod:`.pipeline`). Needs pandas and matplotlib
(``pip install 'swarmphys[reproduce]'``)."""

from .claims import CLAIMS, check_claims, verdicts_markdown, verdicts_text
from .paper import KnownCell, known_cells, listed_cells, paper_cell, zero_cells
from .pipeline import PAPER_SCENARIO, read_results, reproduce, sensitivity, write_outputs

__all__ = ["CLAIMS", "PAPER_SCENARIO", "KnownCell", "check_claims", "known_cells",
           "listed_cells", "paper_cell", "read_results", "reproduce", "sensitivity",
           "verdicts_markdown", "verdicts_text", "write_outputs", "zero_cells"]
