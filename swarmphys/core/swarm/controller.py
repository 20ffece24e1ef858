"""The behavior-based controller: ``V = Σ_b w_b · V_b`` (eq. 1; eq. 4 with the
paper's two behaviors), clipped to ``max_speed``. The result is each robot's
*target* velocity, which the actuator pursues with bounded force.

``robots.clip`` is a reading of the paper: ``sum`` clips the sum (SPEC §1.4), a
behavior's name clips only that weighted term (:func:`clipped_term`) and adds the
others unclipped (docs/reference/model.md, "Readings of the paper").

**The controller protocol.** A ``Simulation(controller=...)`` factory gives, per group,
an object with

- ``command(obs) -> (M, 2)``: target velocities, m/s, one row per robot of ``obs``
  (a :class:`~swarmphys.sensing.observations.Observations`). The step checks it finite; a
  non-finite row stops the run (``SimulationError`` naming the step and the robot);
- optionally ``finite_command``: the very array ``command`` returns when its maker has
  already checked it finite (a learning environment's policy, whose actions were
  checked, clipped and scaled before the step), which the step then does not check
  again; None (the class default here) otherwise. Any other array is checked.

The name was ``_finite_command`` before; a controller that still sets it is read the
same way.
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import SimulationError
from ...jit import kernel
from ...sensing.observations import Observations
from ...spec.behaviors import get_behavior
from ...spec.scenario import Scenario


class Controller:
    """The scenario's behaviors with their parameters and weights.

    The parameters were validated, defaults filled in, when the scenario was
    (:func:`swarmphys.spec.behaviors.validate_behavior_params`); here they only
    become the behavior's parameter objects.
    """

    finite_command: np.ndarray | None = None
    """The protocol's hook (module docstring): the built-in controller's commands are
    always checked."""

    def __init__(self, scenario: Scenario) -> None:
        self.terms = []
        for name, raw in scenario.behaviors.items():
            entry = get_behavior(name)
            params = entry.params.model_construct(**raw)
            if params.weight != 0.0:
                self.terms.append((name, entry.fn, params, entry.trusted))
        self.max_speed = scenario.robots.max_speed
        clip = scenario.robots.clip
        self.clip = None if clip == "sum" else clip
        """The behavior whose weighted term alone ``max_speed`` clips; None: the sum."""

    def command(self, obs: Observations) -> np.ndarray:
        """(N, 2) target velocities, m/s: the weighted sum, each clipped to ``max_speed``
        (or with only the ``robots.clip`` term clipped)."""
        total = np.zeros((len(obs.positions), 2))
        frozen = None   # what a behavior from Python sees: obs.read_only()
        for name, fn, params, trusted in self.terms:
            if not trusted and frozen is None:
                frozen = obs.read_only()
            try:
                v = fn(obs if trusted else frozen, params)
            except ValueError as e:
                if "read-only" not in str(e):
                    raise
                raise SimulationError(
                    f"behavior {name!r} wrote into its observations ({e}): they are the "
                    f"run's own state, handed read-only; copy what you change "
                    f"(np.array(obs.target))") from None
            if name == self.clip:
                if not trusted:
                    v = _checked(name, v, total.shape)
                total += clipped_term(params.weight, v, self.max_speed)
            elif trusted:
                _add_weighted(total, params.weight, v)
            else:
                with np.errstate(over="ignore", invalid="ignore"):  # checked just below
                    total += params.weight * _checked(name, v, total.shape)
                bad = np.flatnonzero(~np.isfinite(total).all(axis=1))
                if len(bad):
                    raise BehaviorOutputError(
                        f"behavior {name!r} × weight {params.weight:g} overflows: the "
                        f"velocity sum is not finite", row=int(bad[0]))
        if self.clip is not None:
            return total
        return clip_speed(total, self.max_speed)


def clipped_term(weight: float, v: np.ndarray, max_speed: float) -> np.ndarray:
    """``weight · v`` with each row clipped to ``max_speed`` (``robots.clip`` naming
    this behavior): the term the top speed bounds when it bounds one term only."""
    term = np.zeros(v.shape)
    _add_weighted(term, weight, np.ascontiguousarray(v, dtype=float))
    return clip_speed(term, max_speed)


def checked_command(controller, obs: Observations) -> np.ndarray:
    """``controller.command(obs)``, checked finite unless it is the array the controller
    holds as ``finite_command`` (the protocol, module docstring); a
    :class:`BehaviorOutputError` names the first row that is not."""
    command = controller.command(obs)
    finite = getattr(controller, "finite_command", None)
    if finite is None:
        finite = getattr(controller, "_finite_command", None)   # the hook's old name
    if command is finite:
        return command
    bad = _first_non_finite_row(command)
    if bad >= 0:
        raise non_finite(command, bad)
    return command


def non_finite(command: np.ndarray, row: int) -> BehaviorOutputError:
    """The failure of a command whose row ``row`` is not finite."""
    return BehaviorOutputError(f"the controller commanded a non-finite velocity "
                               f"{tuple(command[row])}", row=row)


def run_stopped(step: int, robots: np.ndarray, e: BehaviorOutputError) -> SimulationError:
    """The error that stops a run at ``step`` for ``e``, a failure of the command of
    ``robots`` (``e.row`` is a row of them)."""
    who = "" if e.row is None else f"robot {int(robots[e.row])}: "
    return SimulationError(f"step {step}: {who}{e}")


class BehaviorOutputError(SimulationError):
    """A behavior returned something that is not one finite real velocity per robot;
    ``row`` is the first offending row (None when the whole array is wrong)."""

    def __init__(self, message: str, row: int | None = None) -> None:
        super().__init__(message)
        self.row = row


def _checked(name: str, v, shape: tuple[int, int]) -> np.ndarray:
    """A behavior's output as an (N, 2) finite array; anything else is a failure of the run
    (a behavior added from Python can return anything)."""
    v = np.asarray(v)
    if v.dtype.kind not in "fiu":
        raise BehaviorOutputError(f"behavior {name!r} returned {v.dtype} values, expected "
                                  f"real numbers (m/s)")
    v = v.astype(float, copy=False)
    if v.shape != shape:
        raise BehaviorOutputError(f"behavior {name!r} returned an array of shape {v.shape}, "
                                  f"expected {shape} (one velocity per active robot)")
    bad = np.flatnonzero(~np.isfinite(v).all(axis=1))
    if len(bad):
        raise BehaviorOutputError(f"behavior {name!r} returned a non-finite velocity "
                                  f"{tuple(v[bad[0]].tolist())}", row=int(bad[0]))
    return v


def clip_speed(v: np.ndarray, max_speed: np.ndarray | float) -> np.ndarray:
    """Scale rows of ``v`` whose norm exceeds ``max_speed`` back onto it, keeping direction.

    max_speed: m/s, one for all rows or one per row.
    """
    if isinstance(max_speed, (int, float)):
        limit = np.array([float(max_speed)])
    else:
        limit = np.ascontiguousarray(np.broadcast_to(np.asarray(max_speed, dtype=float),
                                                     (len(v),)))
    return _clip(np.ascontiguousarray(v, dtype=float), limit)


@kernel
def _clip(v, limit):
    """limit: (1,) for every row, or (N,) one per row."""
    out = np.empty_like(v)
    for i in range(v.shape[0]):
        lim = limit[i] if limit.shape[0] > 1 else limit[0]
        speed = np.hypot(v[i, 0], v[i, 1])
        scale = lim / speed if speed > lim else 1.0
        out[i, 0], out[i, 1] = v[i, 0] * scale, v[i, 1] * scale
    return out


@kernel
def _add_weighted(total, weight, v):
    """``total += weight * v`` in place, as numpy evaluates it."""
    for i in range(total.shape[0]):
        total[i, 0] += weight * v[i, 0]
        total[i, 1] += weight * v[i, 1]


@kernel
def _first_non_finite_row(v):
    """First row of the (M, 2) ``v`` that is not finite, else −1."""
    for i in range(v.shape[0]):
        if not (math.isfinite(v[i, 0]) and math.isfinite(v[i, 1])):
            return i
    return -1
