"""Benchmarks behind ``swarmphys bench``: the five speed targets of
``docs/notes/performance.md``, measured side by side in one process.

1. overhead: a swarmphys step with the reference ``segment`` lidar against
   the *bare engine* doing the same work in the same world: the same
   ``space.step`` substeps plus one ``segment_query_first`` per ray with the
   same filters (:class:`BareEngine`, a twin world fed the same commands);
2. the ``fast`` lidar: a swarmphys step against that bare engine;
3. scale: steps/s of 1,000 and 10,000 robots, peak memory;
4. the paper's sweep (w1, w2 ∈ 0.1..10, 10,000 runs of square9) with two
   processes, extrapolated from a sample of grid points;
5. step time against robot count, and the slope on a log–log scale;
6. the substep rule: ``closing`` against ``speed`` on crowd1000 and on
   crowd10000 at the default overlap bound, steps/s and mean substeps;
7. the learning environments (extra ``rl``): ``ParallelEnv.step`` on square9 and
   ``SwarmEnv.step`` on crowd1000 against ``Simulation.step`` with the same
   commands, and agent-steps per second;
8. IR-SIM (extra ``compare``): the perf9 world (square9: 9 robots, 12 rays, walls,
   one obstacle, 1 m/s) in IR-SIM and in swarmphys, timed in one process
   (:mod:`swarmphys.tools.compare`);
9. the small-swarm step (:mod:`swarmphys.core.paths.small`): square9's phases with it and
   with the general step, fresh runs alternating in one process; and the rigid paper
   runs (``paper/calibrated_rigid``, ``paper/square9``) on it against the bare engine's
   ``space.step`` with the same substeps (issue 22 item 4), the bare engine's batch
   write and read of the robots timed beside it;
10. maps: a 1000 × 1000 px ``arena.map`` loads in under a second, and the lidar on
    it is at most 2× slower than on the same walls drawn as boxes;
11. steered drives: steps/s of crowd1000_unicycle (1,000 unicycles with a
    robot-frame lidar), and of crowd1000 with only its drive and lidar frame
    changed, at crowd1000's overlap bound;
12. the compiled path (:mod:`swarmphys.core.paths.whole_run`): ``paper/square9_kinematic``
    run whole in one compiled call against the general kinematic step, fresh runs
    alternating in one process, with the compiled run's time split into its kernel
    and its pymunk replay; and a seed of the calibrated kinematic paper grid
    (10,000 runs) estimated from a sample of cells through ``run_batch``.
13. vector environments (extra ``rl``): ``SwarmVectorEnv.step`` agent-steps per second
    (robots × B × steps, zero actions, no policy time) at B = 1, 16, 256 worlds of
    ``paper/square9_kinematic`` and of ``paper/square9`` (rigid), in this process, and
    for rigid worlds in 2 worker processes too;
14. start-up: ``swarmphys --help`` and ``swarmphys scenarios`` in fresh processes
    against a bare interpreter (:mod:`swarmphys.tools.startup`).

Times are CPU time of the measuring thread (``time.thread_time``), so that
other load on the machine does not count against swarmphys; the sweep also
reports wall time.

One module per section (``engine`` for 1–2, ``scale`` for 3 and 5, ``sweep``, ``substeps``,
``envs``, ``irsim``, ``small_swarm``, ``maps``, ``steered``, ``compiled``, ``vector``; 14 is
:mod:`swarmphys.tools.startup`), ``common`` for what they share, ``suite`` to run them all and
``table`` for the formatting. Every name of the former ``tools/bench.py`` is here
(``_phase_run`` as the public ``phase_run``).
"""

from .common import (
    CLOCK,
    DEFAULT_OVERLAP,
    SWEEP_VALUES,
    TARGETS,
    UNICYCLE,
    WHOLE_SWARM_STEPS,
    _endless,
    _in_fresh_process,
    _mark,
    _warm_up,
    scenario,
)
from .compiled import calibration_trial, compiled_run, format_compiled, grid_seed
from .engine import BareEngine, interleave, side_by_side
from .envs import EXACT_ACTIONS, _env_pair, env_overhead, format_envs
from .irsim import format_irsim, irsim_comparison
from .maps import MAP_DOOR_PX, MAP_PIXELS, MAP_ROOMS, MAP_WALL_PX, _map_plan, format_map, map_walls
from .scale import scaling, time_steps
from .small_swarm import (
    FLOOR_SCENARIOS,
    format_floor,
    format_small,
    phase_run,
    small_floor,
    small_step,
)
from .steered import drives, format_drives
from .substeps import format_rules, substep_rules
from .suite import run_benchmarks
from .sweep import _warm_worker, _warm_worker_done, sweep_run, sweep_sample
from .table import format_table, json_ready, plot_scaling
from .vector import VECTOR_SCENARIOS, VECTOR_SIZES, format_vector, vector_envs

__all__ = [
    "CLOCK", "SWEEP_VALUES", "DEFAULT_OVERLAP", "TARGETS", "UNICYCLE", "scenario", "_endless",
    "_warm_up", "WHOLE_SWARM_STEPS", "_in_fresh_process", "_mark", "BareEngine", "side_by_side",
    "interleave", "time_steps", "scaling", "_warm_worker_done", "sweep_run", "_warm_worker",
    "sweep_sample", "substep_rules", "format_rules", "EXACT_ACTIONS", "_env_pair", "env_overhead",
    "format_envs", "irsim_comparison", "format_irsim", "phase_run",
    "small_floor", "format_floor", "FLOOR_SCENARIOS", "small_step", "format_small",
    "MAP_PIXELS", "MAP_ROOMS", "MAP_WALL_PX", "MAP_DOOR_PX", "_map_plan", "map_walls",
    "format_map", "drives", "format_drives", "compiled_run", "grid_seed",
    "calibration_trial", "format_compiled",
    "VECTOR_SCENARIOS", "VECTOR_SIZES", "vector_envs", "format_vector", "run_benchmarks",
    "format_table", "plot_scaling", "json_ready",
]
