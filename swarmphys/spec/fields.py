"""What every scenario section is built from: the frozen :class:`Spec` base and the
strict number and name types, with the bounds of :mod:`swarmphys.spec.limits`."""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, Strict, model_validator
from pydantic_core import PydanticCustomError

from .limits import MAX_GAIN, MAX_LENGTH, MAX_WEIGHT

Float = Annotated[float, Strict()]
"""A number where a float is expected: an int or a float (``dt: 1``), never a bool
(``crash_speed: true`` is not 1 m/s) nor a string (``dt: "0.1"``): pydantic's strict
float."""
Int = Annotated[int, Strict()]
"""A whole number: an int (or a numpy integer, from Python: :class:`Spec` turns it
into one), never a bool (``robots.count: true`` is not one robot), a string or a
float: pydantic's strict int."""

Vec2 = tuple[Annotated[Float, Field(ge=-MAX_LENGTH, le=MAX_LENGTH)],
             Annotated[Float, Field(ge=-MAX_LENGTH, le=MAX_LENGTH)]]
Pos = Annotated[Float, Field(gt=0, le=MAX_LENGTH)]
NonNeg = Annotated[Float, Field(ge=0, le=MAX_LENGTH)]
Prob = Annotated[Float, Field(ge=0, le=1)]
Weight = Annotated[Float, Field(ge=0, le=MAX_WEIGHT)]
Gain = Annotated[Float, Field(ge=0, le=MAX_GAIN)]


def _printable(name: str) -> str:
    """Refuse control characters (NUL, newline, tab, DEL, …: Unicode category Cc) in a
    name: names become window titles, drawn labels and file names (the viewer's
    screenshots, through :func:`swarmphys.output.names.file_stem`)."""
    import unicodedata

    for k, c in enumerate(name):
        if unicodedata.category(c) == "Cc":
            raise PydanticCustomError(
                "control_character", "{found} at position {k} is a control character; a "
                "name is shown and becomes part of file names: use printable characters",
                {"found": f"U+{ord(c):04X}", "k": k})
    return name


Name = Annotated[str, AfterValidator(_printable)]
"""A name a user sees and files are named after: any text but control characters."""

class Spec(BaseModel):
    """Base of every scenario section: frozen, no unknown keys, finite floats."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False,
                              use_attribute_docstrings=True)

    @model_validator(mode="before")
    @classmethod
    def _numpy_integers(cls, data: Any) -> Any:
        """numpy integers (a Python caller's ``np.int64`` count) as ints, which the
        strict :data:`Int` takes; numpy floats are floats already."""
        if isinstance(data, dict) and any(isinstance(v, np.integer) for v in data.values()):
            return {k: int(v) if isinstance(v, np.integer) else v for k, v in data.items()}
        return data
