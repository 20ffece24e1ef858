"""The ``arena`` section: its size, border walls and map."""

from __future__ import annotations

import os
from typing import Annotated

from pydantic import Field, ValidationInfo, field_validator, model_validator

from .fields import Float, Spec
from .limits import ARENA_MAX, ARENA_MIN, MAX_LENGTH

ArenaSide = Annotated[Float, Field(ge=ARENA_MIN, le=ARENA_MAX)]


class Arena(Spec):
    size: tuple[ArenaSide, ArenaSide] = (8.0, 6.0)
    """Width and height in m; the origin is the lower-left corner. With a ``map`` and
    no ``size``, the size of the image (pixels × ``resolution``)."""
    walls: bool = True
    """Solid border walls around the arena."""
    map: str | None = None
    """A PNG (any image Pillow reads) whose dark pixels are static walls, its
    lower-left corner at the origin (:mod:`swarmphys.spec.maps`). A relative path is
    relative to the scenario file's folder; the resolved scenario holds it absolute."""
    resolution: Annotated[Float, Field(gt=0, le=MAX_LENGTH)] | None = None
    """Side of one map pixel, m; required with ``map``."""

    @field_validator("map")
    @classmethod
    def _absolute(cls, v: str | None, info: ValidationInfo) -> str | None:
        if v is None or os.path.isabs(v):
            return v
        base = (info.context or {}).get("base") or os.getcwd()
        return os.path.normpath(os.path.join(base, v))

    @model_validator(mode="after")
    def _read_map(self) -> Arena:
        if self.map is None:
            if self.resolution is not None:
                raise ValueError("arena.resolution: a resolution needs arena.map")
            return self
        if self.resolution is None:
            raise ValueError("arena.resolution: arena.map needs a resolution (m per pixel)")
        from .maps import MapError, load_map

        try:
            walls = load_map(self.map, self.resolution)
        except MapError as e:
            raise ValueError(f"arena.map: {e}") from None
        w, h = walls.extent
        if not (ARENA_MIN <= w <= ARENA_MAX and ARENA_MIN <= h <= ARENA_MAX):
            raise ValueError(f"arena.resolution: arena.map's {walls.pixels[0]} × "
                             f"{walls.pixels[1]} px at "
                             f"{self.resolution:g} m per pixel cover {w:.4g} × {h:.4g} m; each "
                             f"side must be from {ARENA_MIN:g} to {ARENA_MAX:g} m")
        if "size" not in self.model_fields_set:
            return self.model_copy(update={"size": (w, h)})
        return self

    def map_walls(self):
        """The map's :class:`~swarmphys.spec.maps.MapWalls` (None without a map)."""
        if self.map is None:
            return None
        from .maps import load_map

        return load_map(self.map, self.resolution)
