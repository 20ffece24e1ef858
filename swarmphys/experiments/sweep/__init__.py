"""Sweeps: every combination of parameter values × every seed, run serially, in
worker processes or on a Dask cluster, each finished run appended at once to a
results file (:mod:`swarmphys.experiments.results`) so that a stopped sweep resumes.

A run is exactly ``swarmphys run SCENARIO --set ... --set KEY=VALUE ... --seed
SEED``: the worker :func:`run_one` gets the scenario's plain data, the
``--set`` texts and the seed, so it gives the same numbers in any process, on
any machine with the same swarmphys and pymunk. The k-th of ``--seeds N``
(k = 0 … N-1) is ``seed + k``, ``seed`` being the scenario's (or ``--seed``):
the same seeds for every parameter combination (common random numbers), the
first one the scenario's own. The simulation expands each seed through
``numpy.random.SeedSequence``, which hashes it, so neighbouring integers give
independent streams.

One concept per file: :mod:`.grid` (values, grids, seeds), :mod:`.sweep_file`
(the ``sweep:`` file), :mod:`.plan` (every check before the first run),
:mod:`.worker` (one run), :mod:`.executors` (here, worker processes, Dask),
:mod:`.progress` (the progress line) and :mod:`.run` (:func:`run_sweep`).
"""

from ..results import read_results
from .executors import default_jobs
from .grid import MAX_VALUES, expand_grid, parse_values, seed_list, value_text
from .plan import WORLD_SECTIONS, Plan, Run, plan_sweep
from .progress import Progress
from .run import NOTED_FAILURES, SweepFailed, SweepInterrupted, run_sweep
from .sweep_file import SweepSpec, read_sweep_file
from .worker import attempt, failure_message, run_one, versions

__all__ = [
    "MAX_VALUES", "NOTED_FAILURES", "WORLD_SECTIONS", "Plan", "Progress", "Run", "SweepFailed",
    "SweepInterrupted", "SweepSpec", "attempt", "default_jobs", "expand_grid",
    "failure_message", "parse_values", "plan_sweep", "read_results", "read_sweep_file",
    "run_one", "run_sweep", "seed_list", "value_text", "versions",
]
