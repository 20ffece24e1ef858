"""The robot groups of a scenario as per-robot arrays (``robots:`` as a list, SPEC §5).

Robot ids run over the groups in order, so group k is the id range
``start[k]:start[k + 1]``. A scenario whose ``robots`` is one mapping is one
group: every array holds one value repeated, and the code that reads them does
the arithmetic it did before groups existed.
"""

from __future__ import annotations

import numpy as np

from ...spec.scenario import Robots, Scenario, Target


class Groups:
    """Which group each robot is in and the parameters that follow from it.

    Attributes:
        specs: each group's ``robots`` block, in id order.
        names: each group's name (``group<k>`` unless named).
        start: (G + 1,) first id of each group, then the robot count.
        of: (N,) each robot's group index.
        radius, mass, max_speed, max_force: (N,) each robot's, in m, kg, m/s, N.
        targets: each group's target (its own, else the scenario's).
    """

    def __init__(self, specs: tuple[Robots, ...], names: list[str] | None = None,
                 targets: list[Target] | None = None) -> None:
        self.specs = tuple(specs)
        self.names = names if names is not None else [f"group{k}" for k in range(len(specs))]
        self.targets = targets
        counts = [g.count for g in self.specs]
        self.start = np.concatenate([[0], np.cumsum(counts)]).astype(np.intp)
        self.of = np.repeat(np.arange(len(self.specs), dtype=np.intp), counts)
        self.radius = self._each("radius")
        self.mass = self._each("mass")
        self.max_speed = self._each("max_speed")
        self.max_force = self._each("max_force")

    @classmethod
    def of_scenario(cls, scenario: Scenario) -> Groups:
        return cls(scenario.groups, scenario.group_names(),
                   [scenario.group_target(k) for k in range(len(scenario.groups))])

    def _each(self, field: str) -> np.ndarray:
        counts = [g.count for g in self.specs]
        return np.repeat(np.array([getattr(g, field) for g in self.specs], dtype=float), counts)

    def __len__(self) -> int:
        return len(self.specs)

    @property
    def count(self) -> int:
        return int(self.start[-1])

    @property
    def uniform(self) -> bool:
        """Every robot has the same radius (one group, or groups of one size)."""
        return len(self.specs) == 1 or bool(np.all(self.radius == self.radius[0]))

    def spec(self, i: int) -> Robots:
        """Robot ``i``'s ``robots`` block."""
        return self.specs[int(self.of[i])]

    def ids(self, k: int) -> range:
        """Robot ids of group ``k``."""
        return range(int(self.start[k]), int(self.start[k + 1]))

    def rows(self, k: int, idx: np.ndarray) -> slice:
        """The slice of the sorted ids ``idx`` that are in group ``k``."""
        lo, hi = np.searchsorted(idx, self.start[k:k + 2])
        return slice(int(lo), int(hi))

    def grow(self) -> None:
        """One more robot at the end of the ids, of the last group (``World.add``)."""
        k = len(self.specs) - 1
        g = self.specs[k]
        self.of = np.append(self.of, k)
        self.start = self.start.copy()
        self.start[-1] += 1
        for field in ("radius", "mass", "max_speed", "max_force"):
            setattr(self, field, np.append(getattr(self, field), getattr(g, field)))
