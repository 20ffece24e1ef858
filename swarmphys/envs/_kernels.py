"""The environments' compiled passes, in one module so that numba's cache, which is
kept per source file, never runs :func:`settle` with a stale copy of a pass it calls.

Each pass computes what the numpy or Python it replaces computes, operation for
operation (never ``fastmath``), so the environments' numbers keep their bits. They are
the project's kernels (:func:`swarmphys.jit.kernel`): compiled by the warm-up
(:mod:`swarmphys.tools.warmup`), and stepped as Python with the same bits when the
kernels are interpreted (tests/core/test_jit.py).
"""

from __future__ import annotations

import math

import numpy as np

from swarmphys import Status
from swarmphys.core.paths.small import pairwise_sum
from swarmphys.core.swarm.controller import _clip
from swarmphys.jit import kernel

ARRIVED = int(Status.ARRIVED)


@kernel
def take_actions(a, max_speed, limit, pos, tx, ty, radius, command, work):
    """Into ``command``: each action clipped to [-1, 1] × ``max_speed`` (m/s); into
    ``work[0]`` (see :func:`settle`): each robot's distance to the target's edge
    (``max(0, |p − c| − r)``, m). Returns the first row with a non-finite action (then
    nothing is valid); else −2 if a command's speed exceeds ``limit`` (PolicyController
    clips it), −1 if none does. ``np.hypot``, as the controller's check: the C
    library's ``hypot`` compiled and interpreted (CPython's ``math.hypot`` is not)."""
    out = -1
    for i in range(a.shape[0]):
        x, y = a[i, 0], a[i, 1]
        if not (math.isfinite(x) and math.isfinite(y)):
            return i
        vx = min(max(x, -1.0), 1.0) * max_speed
        vy = min(max(y, -1.0), 1.0) * max_speed
        command[i, 0] = vx
        command[i, 1] = vy
        if np.hypot(vx, vy) > limit:
            out = -2
        work[0, i] = max(np.hypot(pos[i, 0] - tx, pos[i, 1] - ty) - radius, 0.0)
    return out


@kernel
def after_step(pos, status, arrival_step, robots, steps, tx, ty, radius, after, arrived):
    """Into ``arrived``: the robots that arrived in step ``steps``; into ``after``: their
    distance to the target's edge, 0 once arrived (a removed robot has no position)."""
    for k in range(robots.shape[0]):
        i = robots[k]
        arrived[k] = arrival_step[i] == steps
        if arrived[k] or status[i] == ARRIVED:
            after[k] = 0.0
        else:
            after[k] = max(np.hypot(pos[i, 0] - tx, pos[i, 1] - ty) - radius, 0.0)


@kernel
def reward_sum(codes, weights, bonus, before, after, coll, arrived, out):
    """``Σ_t weight_t · f_t`` per robot as :meth:`Reward.__call__` adds the arrays (from 0,
    term by term): progress ``before − after``, collisions ``coll``, arrival
    ``bonus · arrived``. Returns the first robot whose sum is not finite, else −1."""
    for i in range(out.shape[0]):
        total = 0.0
        for k in range(codes.shape[0]):
            c = codes[k]
            if c == 0:
                total += weights[k] * (before[i] - after[i])
            elif c == 1:
                total += weights[k] * coll[i]
            else:
                total += weights[k] * (bonus[k] * (1.0 if arrived[i] else 0.0))
        out[i] = total
        if not math.isfinite(total):
            return i
    return -1


@kernel
def observe(codes, readings, inv_range, target, pos, leader, has_leader, vel, out):
    """The built-in observation terms (lidar 0, target 1, leader 2, velocity 3) in the
    order of ``codes``, as the term functions compute them (rounded to float32 at the
    end, as there)."""
    for i in range(pos.shape[0]):
        col = 0
        for code in codes:
            if code == 0:
                for r in range(readings.shape[1]):
                    out[i, col] = min(readings[i, r] * inv_range, 1.0)
                    col += 1
            elif code == 1:
                out[i, col] = target[0] - pos[i, 0]
                out[i, col + 1] = target[1] - pos[i, 1]
                col += 2
            elif code == 2:
                if has_leader[i]:
                    out[i, col] = leader[i, 0] - pos[i, 0]
                    out[i, col + 1] = leader[i, 1] - pos[i, 1]
                else:
                    out[i, col] = 0.0
                    out[i, col + 1] = 0.0
                col += 2
            else:
                out[i, col] = vel[i, 0]
                out[i, col + 1] = vel[i, 1]
                col += 2


def settle_constants(xyr, inv_range: float, terms, codes) -> np.ndarray:
    """The constants of :func:`settle` as one array (a numba call costs per array
    argument): the target's centre and radius ``xyr``, ``1 / lidar.range``, the number
    of reward terms, their codes, weights and bonuses (``terms``, (3, k)), then the
    observation's term codes."""
    return np.concatenate([xyr, [inv_range, terms.shape[1]], terms.ravel(),
                           np.asarray(codes, float)])


@kernel
def settle(pos, status, arrival_step, robots, steps, consts, work, readings, opos, leader,
           has_leader, vel, obs):
    """The end of an environment's step in one call (a numba call costs about as much
    per array argument as these passes on nine robots): :func:`after_step`,
    :func:`reward_sum` (``work``: (3, M) the distances before the step, the collision
    term and, written here, the rewards) and :func:`observe` of the next step into
    ``obs`` (the target is the scenario's); ``consts`` as :func:`settle_constants`
    packs them. Returns what :func:`reward_sum` returns."""
    m = robots.shape[0]
    k = int(consts[4])
    terms = consts[5:5 + 3 * k].reshape(3, k)
    codes = consts[5 + 3 * k:].astype(np.int64)
    after = np.empty(m)
    arrived = np.empty(m, np.bool_)
    after_step(pos, status, arrival_step, robots, steps, consts[0], consts[1], consts[2],
               after, arrived)
    bad = reward_sum(terms[0].astype(np.int64), terms[1], terms[2], work[0], after, work[1],
                     arrived, work[2])
    observe(codes, readings, consts[3], consts[:2], opos, leader, has_leader, vel, obs)
    return bad


@kernel
def clip_over(v, max_speed, limit):
    """``PolicyController``'s clip: the rows of ``v`` whose speed exceeds ``limit``
    scaled onto ``max_speed`` (``controller._clip``, m/s), the others as they are."""
    lim = np.empty(v.shape[0])
    for k in range(v.shape[0]):
        lim[k] = max_speed if np.hypot(v[k, 0], v[k, 1]) > limit else np.inf
    return _clip(v, lim)


# --- B worlds at once (SwarmVectorEnv on the compiled step) ---------------------------


@kernel
def vector_actions(actions, stepping, idx, m_of, mine, max_speed, limit, tx, ty, radius,
                   commands, before):
    """:func:`take_actions` of every stepping world's sensed robots (world b's rows
    ``idx[b, :m_of[b]]`` of ``actions``) into ``commands`` (B, N, 2, by robot) and
    ``before`` (B, N, by row), with ``PolicyController.command``'s clip (:func:`clip_over`)
    of a world whose commands exceed ``limit``. Returns (world,
    row) of the first non-finite action, else (−1, −1); then nothing is valid."""
    for b in range(stepping.shape[0]):
        if not stepping[b]:
            continue
        m = m_of[b]
        a = np.empty((m, 2))
        for k in range(m):
            a[k, 0], a[k, 1] = actions[b, idx[b, k], 0], actions[b, idx[b, k], 1]
        command = np.empty((m, 2))
        work = np.zeros((1, m))
        out = take_actions(a, max_speed, limit, mine[b, :m], tx, ty, radius, command, work)
        if out >= 0:
            return b, out
        if out == -2:
            command = clip_over(command, max_speed, limit)
        for k in range(m):
            i = idx[b, k]
            commands[b, i, 0], commands[b, i, 1] = command[k, 0], command[k, 1]
            before[b, k] = work[0, k]
    return -1, -1


@kernel
def vector_settle(stepped, robots, m_before, pos, status, arrival_step, steps, consts,
                  before, coll, idx, m_of, readings, mine, est, has, vel, rewards, totals, obs,
                  alive):
    """:func:`settle` of every world that ``stepped`` (its rewards into ``rewards`` (B, N)
    by robot and their sum, numpy's, into ``totals``) and :func:`observe` of every world's
    sensed robots into ``obs`` (B, N, K; zero rows for the others), and which robots
    they are into ``alive`` (B, N). ``robots``,
    ``m_before``: each world's robots of the step; ``before``, ``coll`` (B, N) by row.
    Returns (world, row) of the first non-finite reward, else (−1, −1)."""
    k = int(consts[4])
    codes = consts[5 + 3 * k:].astype(np.int64)
    for b in range(stepped.shape[0]):
        m = m_of[b]
        lead = np.empty((m, 2))
        heard = np.empty(m, np.bool_)
        v = np.empty((m, 2))
        for j in range(m):
            i = idx[b, j]
            lead[j, 0], lead[j, 1] = est[b, i, 0], est[b, i, 1]
            heard[j] = has[b, i]
            v[j, 0], v[j, 1] = vel[b, i, 0], vel[b, i, 1]
        out = np.empty((m, obs.shape[2]), np.float32)
        obs[b] = 0.0
        rewards[b] = 0.0
        if stepped[b]:
            mb = m_before[b]
            work = np.empty((3, mb))
            for j in range(mb):
                work[0, j], work[1, j] = before[b, j], coll[b, j]
            bad = settle(pos[b], status[b], arrival_step[b], robots[b, :mb], steps[b], consts,
                         work, readings[b, :m], mine[b, :m], lead, heard, v, out)
            if bad >= 0:
                return b, bad
            for j in range(mb):
                rewards[b, robots[b, j]] = work[2, j]
            totals[b] = pairwise_sum(work[2], mb)
        else:
            observe(codes, readings[b, :m], consts[3], consts[:2], mine[b, :m], lead, heard,
                    v, out)
            totals[b] = 0.0
        alive[b] = False
        for j in range(m):
            obs[b, idx[b, j]] = out[j]
            alive[b, idx[b, j]] = True
    return -1, -1
