"""What a step path is: the state a step's phases hand each other, and the model a
path declares it covers.

A :class:`~swarmphys.core.simulation.Simulation` steps its run on one *path*
(``Simulation(step=...)``, the report's ``step_path``), an explicit strategy object:

- ``general``, :class:`~swarmphys.core.simulation.GeneralStep`: every scenario;
- ``small``, :class:`~swarmphys.core.paths.small.SmallStep`: rigid swarms of up to 64 robots
  inside :data:`swarmphys.core.paths.small.MODEL`;
- ``compiled``, :class:`~swarmphys.core.simulation.CompiledRun`: whole kinematic runs
  inside :func:`swarmphys.core.paths.whole_run.refusal`.

Each strategy answers ``refusal(sim)``: None when it models ``sim``'s run, else why
not, in words a user reads (``swarmphys run --step small`` prints it, exit 2;
[Simulation.refusal][swarmphys.Simulation.refusal] gives it for any path). A
stepwise strategy is made with ``strategy(sim)`` and gives the step's
``phases(general)``: the (phase, function) pairs of :data:`PHASES` in order, its own
in place of the general ones it replaces. Every phase reads and writes the run's
public state: the Simulation's documented attributes (``status``, ``steps``,
``last_scan``, ...) and its :class:`StepState` (``sim.state``), never a private
attribute. The numbers are the same on every path.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from ...sensing.observations import Observations
from ...spec import scenario as spec

PHASES = ("faults", "leader", "scan", "behaviors", "actuation", "physics", "events",
          "arrivals", "metrics", "end")
"""The phases of a step, in order (observers also hear ``"reset"`` and ``"begin"``)."""


class Scan(NamedTuple):
    """What the robots that were active at the start of the last step sensed and were
    told to do."""

    robots: np.ndarray
    """(M,) their indices, ascending."""
    readings: np.ndarray
    """(M, rays) lidar readings with noise, dropout and lidar faults, m (inf: none)."""
    command: np.ndarray
    """(M, 2) target velocities the controller gave them, m/s."""

    def whole(self, field: str, n: int, fill: float) -> np.ndarray:
        """``field`` for all ``n`` robots, ``fill`` in the rows of those that did not scan."""
        part = getattr(self, field)
        if len(self.robots) == n:
            return part
        out = np.full((n, part.shape[1]), fill)
        out[self.robots] = part
        return out


class StepState:
    """What the phases of one step hand each other (``Simulation.state``).

    The leader phase starts it (:meth:`begin`): the robots as the step found them and
    their leader; the scan phase adds what they sensed; the metrics phase the robots
    it counted. Every path writes the same fields, so any phase of one path can
    follow a phase of another (a learning environment's controller runs the general
    behaviors phase inside the small step). The arrays are the run's own: read them,
    do not write into them.
    """

    __slots__ = ("positions", "velocities", "robots", "everyone", "leader", "has_leader",
                 "_sensed", "_sense", "group_rows", "active")

    def __init__(self) -> None:
        self.positions: np.ndarray | None = None
        """(N, 2) every robot's centre at the step's start, m (NaN: removed)."""
        self.velocities: np.ndarray | None = None
        """(N, 2) every robot's velocity at the step's start, m/s."""
        self.robots: np.ndarray | None = None
        """(M,) ascending indices of the robots active at the step's start: those that
        scan and are commanded."""
        self.everyone = False
        """Every robot is active (then :meth:`rows` returns whole arrays)."""
        self.leader: np.ndarray | None = None
        """(N, 2) the leader each robot estimates (eq. 3), m."""
        self.has_leader: np.ndarray | None = None
        """(N,) bool: the robot has a leader to steer by."""
        self._sensed: Observations | tuple[Observations, ...] | None = None
        self._sense = None   # makes _sensed on first read (a path that needs no object)
        self.group_rows: list = []
        """Per group, its rows of :attr:`robots` (empty: one group, nothing to split)."""
        self.active: np.ndarray | None = None
        """(N,) bool: the robots the metrics phase counted as active (the end rules'
        view of the swarm)."""

    def begin(self, positions: np.ndarray, velocities: np.ndarray, robots: np.ndarray,
              leader: np.ndarray, has_leader: np.ndarray) -> None:
        """The step's start: the robots as the physics left them and their leader."""
        self.positions, self.velocities, self.robots = positions, velocities, robots
        self.everyone = len(robots) == len(positions)
        self.leader, self.has_leader = leader, has_leader

    @property
    def sensed(self) -> Observations | tuple[Observations, ...] | None:
        """What the behaviors see (one Observations per group when grouped); None
        outside a begun step. A path whose behaviors read the arrays themselves hands
        over a function that makes it (:meth:`sense_later`), called on the first read."""
        if self._sense is not None:
            self._sensed, self._sense = self._sense(), None
        return self._sensed

    @sensed.setter
    def sensed(self, obs: Observations | tuple[Observations, ...] | None) -> None:
        self._sensed, self._sense = obs, None

    def sense_later(self, make) -> None:
        """The step is begun; :attr:`sensed` is ``make()``, made when first read."""
        self._sensed, self._sense = None, make

    @property
    def begun(self) -> bool:
        """A step is begun (sensed) and waits for its commands."""
        return self._sensed is not None or self._sense is not None

    def rows(self, a: np.ndarray) -> np.ndarray:
        """``a``'s rows of the scanning robots (``a`` itself when everyone scans)."""
        return a if self.everyone else a[self.robots]


class StepPath(Protocol):
    """A stepwise path (module docstring): the strategy a Simulation steps its run with."""

    name: str
    """Its ``step_path`` (``Simulation(step=name)``)."""

    @classmethod
    def refusal(cls, sim) -> str | None:
        """Why ``sim``'s run is outside this path's model, or None when it is inside."""

    def phases(self, general: dict) -> tuple[tuple, ...]:
        """The step's phases, (name, function) in :data:`PHASES` order, with this path's in
        place of the general ones (``general``: name → the Simulation's own)."""


class Model:
    """The scenario a path models, block by block: each block type (a model of
    :mod:`swarmphys.spec.scenario`) with the keys the path knows.

    A block of a type the model does not list, or a key it does not know set away from
    its default (a feature added to the format since), is outside it; the keys in
    ``opaque`` are not looked into (they change the start, the events or an
    environment, not the arithmetic of the path). So a new feature takes the general
    step until a path says it models it.
    """

    def __init__(self, known: dict[type, set[str]], opaque: set[str] = frozenset()) -> None:
        self.known = {t: frozenset(keys) for t, keys in known.items()}
        """Block type → the keys of it the path models."""
        self.opaque = frozenset(opaque)

    def extended(self, more: dict[type, set[str]]) -> Model:
        """This model with more keys (and block types): a path that models more."""
        known = {t: set(keys) for t, keys in self.known.items()}
        for t, keys in more.items():
            known.setdefault(t, set()).update(keys)
        return Model(known, self.opaque)

    def narrowed(self, less: dict[type, set[str] | None]) -> Model:
        """This model without some keys (a block type mapped to None: without the type)."""
        known = {t: set(keys) for t, keys in self.known.items()}
        for t, keys in less.items():
            if keys is None:
                known.pop(t, None)
            else:
                known[t] = known.get(t, set()) - set(keys)
        return Model(known, self.opaque)

    def outside(self, block, where: str = "") -> str | None:
        """The first part of ``block`` (a scenario, or a block of one at ``where``,
        dotted as the errors name keys) outside the model, or None."""
        known = self.known.get(type(block))
        if known is None:
            return f"{where or 'the scenario'}: a {type(block).__name__}"
        for key, default in _defaults(type(block)).items():
            value = getattr(block, key)
            if key not in known:
                if value != default:
                    return f"{f'{where}.{key}' if where else key} (not modelled here)"
            elif key not in self.opaque and isinstance(value, (list, spec.Spec)):
                at = f"{where}.{key}" if where else key
                parts = ((f"{at}.{i}", p) for i, p in enumerate(value)) \
                    if isinstance(value, list) else [(at, value)]
                for at_part, part in parts:
                    if isinstance(part, spec.Spec):
                        why = self.outside(part, at_part)
                        if why is not None:
                            return why
        return None


_DEFAULTS: dict[type, dict] = {}


def _defaults(block_type: type) -> dict:
    """Each key of a scenario block type → its default (made once per type: pydantic's
    ``get_default`` is most of :meth:`Model.outside`'s time, which every run asks)."""
    out = _DEFAULTS.get(block_type)
    if out is None:
        out = _DEFAULTS[block_type] = {
            key: field.get_default(call_default_factory=True)
            for key, field in block_type.model_fields.items()}
    return out
