"""Names that become file names: a scenario's ``name`` is the user's text, a file name
is the file system's; the one crossing between them is :func:`file_stem`."""

from __future__ import annotations

import unicodedata

MAX_STEM = 100
"""Characters kept of a name: with a suffix, well under the 255 bytes of a file name."""

_KEPT = "-_."


def file_stem(name: str, default: str = "scenario") -> str:
    """``name`` as a safe part of a file name: letters, digits, ``-``, ``_`` and ``.``
    kept, every other character (path separators, control characters, spaces,
    ``<>:"|?*``) replaced by ``_``, leading dots, dashes and underscores dropped (no
    hidden file, no ``..``, no option), at most :data:`MAX_STEM` characters;
    ``default`` when nothing is left. ``"../escaped"`` → ``"escaped"``."""
    stem = "".join(c if (c.isalnum() and unicodedata.category(c) != "Cc") or c in _KEPT
                   else "_" for c in name)
    stem = stem.lstrip("._-")[:MAX_STEM].rstrip(".")
    return stem or default
