"""Drives: how the behaviors' velocity V becomes what a robot's motors do
(``robots.drive``, docs/reference/model.md "Drives").

A holonomic robot pursues V itself. A unicycle or differential-drive robot
can only drive along its heading θ and turn; V becomes a forward speed v and
a turning rate ω, once per control step:

    Δθ = angle(V) − θ, wrapped to (−π, π]
    v  = clip(|V| cos Δθ, 0, max_speed)            (no reverse: behind, it turns first)
    ω  = clip(heading_gain · Δθ, ±max_angular_speed)

and V = 0 gives v = ω = 0 (the heading is held). A differential drive then
splits (v, ω) into wheel speeds v_l,r = v ∓ ω b/2, clips each to
[−max_speed, max_speed] and recombines them, v = (v_l + v_r)/2 and
ω = (v_r − v_l)/b: the wheel base b bounds the turning rate while driving.

Parameters are per-robot arrays, so robots of different groups can share one call.
A registered drive (:func:`swarmphys.register_drive`, a :class:`SteeredDrive`) gives
its own (v, ω) for its robots' rows; the world follows them as a unicycle's.
"""

from __future__ import annotations

import math

import numpy as np

from ...jit import kernel
from ...spec.drives import BUILTIN_TYPES, registered_drives
from ...spec.scenario import DifferentialDrive, Robots, UnicycleDrive

HOLONOMIC, UNICYCLE, DIFFERENTIAL = 0, 1, 2
"""Drive codes of :attr:`DriveParams.kind`."""
REGISTERED = 3
"""The code of the first registered drive of a world (:attr:`DriveParams.models`);
``REGISTERED + k`` is its ``k``-th."""


class SteeredDrive:
    """Base of a registered drive (:func:`swarmphys.register_drive`): one instance per
    group, built with its validated ``robots.drive`` mapping and its ``robots`` block.

    The world moves the robot as it moves a unicycle's: forward at v along the heading,
    turning at ω, both aimed at every substep. :meth:`commands` is the drive's whole
    model; the environments' ``action="drive"`` clips a direct (v, ω) to
    ``robots.max_speed`` and :attr:`max_angular_speed`."""

    name = ""
    """The ``type`` it is registered under (set by ``register_drive``)."""

    def __init__(self, params, robots: Robots) -> None:
        self.params = params
        self.robots = robots

    @property
    def max_angular_speed(self) -> float:
        """Largest |ω|, rad/s: the parameters' ``max_angular_speed`` when they have one."""
        return float(getattr(self.params, "max_angular_speed", math.inf))

    def commands(self, velocity: np.ndarray, heading: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(v, ω), (M,) each, m/s and rad/s, of M robots with target velocities
        ``velocity`` (M, 2) m/s and headings ``heading`` (M,) rad."""
        raise NotImplementedError


class DriveParams:
    """Each robot's drive as arrays (N,): ``kind`` (a code above), ``max_speed`` (m/s),
    ``gain`` (1/s), ``max_omega`` (rad/s), ``half_base`` (m, b/2; 0 without wheels)."""

    def __init__(self, kind, max_speed, gain, max_omega, half_base, models=()) -> None:
        self.models = list(models)
        """The registered drives (:class:`SteeredDrive`): ``kind`` ``REGISTERED + k`` is
        ``models[k]``."""
        self.kind = np.ascontiguousarray(kind, dtype=np.int64)
        self.max_speed = np.ascontiguousarray(max_speed, dtype=float)
        self.gain = np.ascontiguousarray(gain, dtype=float)
        self.max_omega = np.ascontiguousarray(max_omega, dtype=float)
        self.half_base = np.ascontiguousarray(half_base, dtype=float)

    @classmethod
    def of(cls, robots: Robots, count: int) -> DriveParams:
        """``count`` robots of one ``robots`` block."""
        d = robots.drive
        kind, gain, omega, half, models = HOLONOMIC, 0.0, math.inf, 0.0, ()
        if d.type not in BUILTIN_TYPES:
            model = registered_drives()[d.type].cls(d, robots)
            kind, omega, models = REGISTERED, model.max_angular_speed, (model,)
        elif isinstance(d, UnicycleDrive):
            kind, gain, omega = UNICYCLE, d.heading_gain, d.max_angular_speed
        elif isinstance(d, DifferentialDrive):
            kind, gain, half = DIFFERENTIAL, d.heading_gain, d.wheel_base / 2
            omega = d.max_angular_speed if d.max_angular_speed is not None \
                else robots.max_speed / half
        full = np.full
        return cls(full(count, kind), full(count, robots.max_speed), full(count, gain),
                   full(count, omega), full(count, half), models)

    @classmethod
    def of_groups(cls, specs, counts) -> DriveParams:
        """Each group's ``count`` robots with its own ``robots`` block's drive, in
        group order (the robots' ids)."""
        parts = [cls.of(rb, int(n)) for rb, n in zip(specs, counts)]
        models = []
        for p in parts:
            p.kind[p.kind >= REGISTERED] += len(models)
            models += p.models
        names = ("kind", "max_speed", "gain", "max_omega", "half_base")
        return cls(*(np.concatenate([getattr(p, n) for p in parts]) for n in names), models)

    @property
    def steered(self) -> bool:
        """Some robot has a heading that matters (a unicycle or differential drive)."""
        return bool(np.any(self.kind != HOLONOMIC))

    def append(self, other: DriveParams) -> None:
        """One more robot (``World.add``) with ``other``'s first row."""
        if other.kind[0] >= REGISTERED:
            other.kind[:1] = REGISTERED + len(self.models)
            self.models.append(other.models[0])
        for name in ("kind", "max_speed", "gain", "max_omega", "half_base"):
            setattr(self, name, np.append(getattr(self, name), getattr(other, name)[:1]))

    def commands(self, idx: np.ndarray, velocity: np.ndarray, heading: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """(v, ω) of robots ``idx``, (M,) each: m/s along the heading and rad/s, from
        their target velocities ``velocity`` (M, 2) m/s and headings ``heading`` (M,) rad.
        A holonomic robot's v is |V| and its ω 0 (it is not steered)."""
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        velocity = np.ascontiguousarray(velocity, dtype=float)
        heading = np.ascontiguousarray(heading, dtype=float)
        kind = self.kind[idx]
        v, w = _commands(velocity, heading, kind, self.max_speed[idx], self.gain[idx],
                         self.max_omega[idx], self.half_base[idx])
        for k, model in enumerate(self.models):   # registered drives, each its own rule
            rows = np.flatnonzero(kind == REGISTERED + k)
            if len(rows):
                v[rows], w[rows] = model.commands(velocity[rows], heading[rows])
        return v, w


@kernel
def _commands(velocity, heading, kind, max_speed, gain, max_omega, half_base):
    """The rule of the module docstring, robot by robot."""
    n = velocity.shape[0]
    v, w = np.zeros(n), np.zeros(n)
    for i in range(n):
        vx, vy = velocity[i, 0], velocity[i, 1]
        speed = np.hypot(vx, vy)
        if kind[i] == 0:
            v[i] = speed
            continue
        if speed == 0.0:
            continue
        d = math.atan2(vy, vx) - heading[i]
        d = math.pi - (math.pi - d) % (2.0 * math.pi)  # (−π, π]
        fwd = min(max(speed * math.cos(d), 0.0), max_speed[i])
        turn = min(max(gain[i] * d, -max_omega[i]), max_omega[i])
        if kind[i] == 2:
            fwd, turn = wheels(fwd, turn, half_base[i], max_speed[i])
        v[i], w[i] = fwd, turn
    return v, w


@kernel
def wheels(fwd, turn, half_base, lim):
    """A differential drive's (v, ω) through its wheels: v_l,r = v ∓ ω b/2 each
    clipped to [−lim, lim], recombined (the module docstring's rule)."""
    left = min(max(fwd - turn * half_base, -lim), lim)
    right = min(max(fwd + turn * half_base, -lim), lim)
    return 0.5 * (left + right), (right - left) / (2.0 * half_base)


@kernel
def direct_commands(v, w, kind, max_speed, max_omega, half_base):
    """(v, ω) commanded directly (a learning environment's ``action="drive"``), as the
    drive can follow them: v clipped to [−max_speed, max_speed] (a direct command may
    reverse), ω to ±max_omega, then a differential drive's wheels (:func:`wheels`).
    Holonomic robots (``kind`` 0) are left as given."""
    n = v.shape[0]
    out_v, out_w = v.copy(), w.copy()
    for i in range(n):
        if kind[i] == 0:
            continue
        fwd = min(max(v[i], -max_speed[i]), max_speed[i])
        turn = min(max(w[i], -max_omega[i]), max_omega[i])
        if kind[i] == 2:
            fwd, turn = wheels(fwd, turn, half_base[i], max_speed[i])
        out_v[i], out_w[i] = fwd, turn
    return out_v, out_w
