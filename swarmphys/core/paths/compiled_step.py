"""The compiled step: B kinematic worlds advanced by one control step in one numba call,
with each world's commands given from outside or the controller's own (issue 22).

The worlds are those of the compiled run's model (:func:`whole_run.refusal`). A step
is the compiled run's loop body, the same kernels in the same order
(:func:`whole_run._command`, ``_act`` and ``_sense``, which call ``small._leader_pass``
(with ``leader.over``'s members, ``whole_run._leader_over``), ``_control_pass``,
``_book`` and ``raycast.cast_scan``), so a world stepped here goes through the
numbers of the general kinematic step bit for bit.
:class:`~swarmphys.core.paths.stepped_worlds.Worlds` holds the B worlds' state as stacked
arrays; :func:`step_many` steps them, spread over numba's threads (``numba.prange``:
the worlds are independent). This file holds only kernels: an edit to any kernel file
recompiles every kernel (:mod:`~swarmphys.jit`), so the Python classes live in
:mod:`swarmphys.core.paths.stepped_worlds`, which is not one.

Two callers:

- :class:`~swarmphys.core.paths.stepped_worlds.CompiledStep`, ``Simulation.step()`` on the
  compiled path (B = 1): for runs that something watches step by step (a viewer, a
  recorder, observers, a step loop), where the whole-run call cannot stand in. The
  world's pymunk space is stepped too, every substep, with the positions the kernel
  moved the robots to (only the detection, as the compiled run's replay): pymunk's
  broad phase decides which robot of a pair comes first in an event and the order of
  one substep's begins, and that choice depends on the space's whole history, so the
  space must see every substep of every step. The events of the run are then
  pymunk's own, through the run's :class:`~swarmphys.core.records.events.CollisionRecorder`,
  as on the general path; each step checks them against the kernel's (the same steps,
  pairs, speeds and crashes).
- the vector environment (:class:`swarmphys.envs.SwarmVectorEnv`), B worlds with the
  policy's commands. Its rewards need each robot's new collision episodes, which do
  not depend on that order (a pair opens an episode or not whichever robot is
  first), so it steps no pymunk space at all.
"""

from __future__ import annotations

from ...jit import kernel, parallel_kernel, prange
from . import whole_run

SKIP, STEP, SENSE = 0, 1, 2
"""A world's mode in :func:`step_many`: left alone; stepped, then sensed for the next
step; only sensed (a world at step 0)."""


@parallel_kernel
def step_many(mode, *world):
    """Every world b (row b of each state array,
    :class:`~swarmphys.core.paths.stepped_worlds.Worlds`) by its ``mode[b]``: a step
    (:data:`STEP`: the behaviors phase, ``whole_run._command``, or with ``given``
    the rows of ``commands`` of the robots it senses; the actuation; ``whole_run._act``)
    and then the sense of the next step (``whole_run._sense``; after the last step, the
    final state's, not counted in the leader spread). A world whose controller gives
    a non-finite command is left as it was, ``bad[b]`` the row (else −1). ``world``:
    :func:`_step_world`'s arguments after ``mode``, handed on as they came (numba
    spreads the tuple into the call, so nothing is packed)."""
    for b in prange(mode.shape[0]):
        _step_world(b, mode, *world)


@kernel
def _step_world(b, mode, commands, given, pos, status, in_world, moving, arrival_step,
                applied, ring, touch_rr, touch_c, touch_s, touch_p, gjk, fat, pairs,
                pending, removed, ev_int, ev_float, crash_steps, crash_robots, tally,
                counts, ints, floats, idx, m_of, est, has, point, led, mine, readings,
                command, bad, ref, r, radii, dt, max_steps, target, target_radius,
                on_arrival, ux, uy, reach, lidar_radius, circles, segments, polys,
                poly_count, poly_box, cos_ray, sin_ray, terms, weights, perpendicular,
                params, ccircles, csegments, cpolys, crash_speed, debounce, has_stall,
                window, stall_distance, max_substeps_cap, stops, once, over):
    """World b of :func:`step_many`, its loop body in one call that numba keeps out of
    line: with the inlined kernels in the loop itself, their early returns gave the
    ``prange`` loop more than one exit, and numba ran it serially."""
    if mode[b] == 0:
        return
    (s_point, s_idx, s_est, s_has, s_mine, s_out, s_first, s_who, s_txy, s_scratch, s_ref,
     s_command) = whole_run._scratch(pos.shape[1], ux.shape[1])
    bad[b] = -1
    if mode[b] == 1:
        m = m_of[b]
        if given:
            for k in range(m):
                i = idx[b, k]
                command[b, k, 0], command[b, k, 1] = commands[b, i, 0], commands[b, i, 1]
        else:
            c, wrong = whole_run._command(readings[b, :m], mine[b, :m], idx[b, :m], est[b],
                                          has[b], ref[b], target, cos_ray, sin_ray, terms,
                                          weights, perpendicular, params, s_ref, s_command)
            command[b, :m] = c
            if wrong >= 0:
                bad[b] = wrong
                return
        applied[b] = 0.0
        for k in range(m):
            i = idx[b, k]
            applied[b, i, 0], applied[b, i, 1] = command[b, k, 0], command[b, k, 1]
        ints[b, whole_run.N_EV] = 0
        ints[b, whole_run.N_CRASH] = 0
        tally[b] = 0.0
        whole_run._act(pos[b], status[b], in_world[b], moving[b], arrival_step[b],
                       applied[b], ring[b], touch_rr[b], touch_c[b], touch_s[b],
                       touch_p[b], gjk[b], fat[b], pairs[b], pending[b], removed[b],
                       ev_int[b], ev_float[b], crash_steps[b], crash_robots[b], tally[b],
                       counts[b], ints[b], floats[b], target, ccircles, csegments, cpolys,
                       crash_speed, whole_run._rules(
                           r, dt, max_steps, target_radius, on_arrival, debounce, has_stall,
                           window, stall_distance, max_substeps_cap, stops, once, over,
                           False))
    p, ix, e, h, mn, rd, members = whole_run._sense(
        pos[b], status[b], arrival_step[b], in_world[b], removed[b], over, radii, ux, uy,
        lidar_radius, reach, circles, segments, polys, poly_count, poly_box, s_point, s_idx,
        s_est, s_has, s_mine, s_out, s_first, s_who, s_txy, s_scratch)
    m = len(ix)
    m_of[b] = m
    point[b] = p
    led[b] = members > 0
    idx[b, :m] = ix
    est[b] = e
    has[b] = h
    mine[b, :m] = mn
    readings[b, :m] = rd
    if ints[b, whole_run.CODE] == 0:   # the next step begins: its leader is counted
        whole_run._count_leader(ints[b], m, led[b])
