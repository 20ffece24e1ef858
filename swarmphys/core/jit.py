"""The compiled kernels' one-time cost, kept out of every timing.

The hot loops are numba kernels compiled on first use (``cache=True``): the
first run on a machine compiles them (seconds), later runs load them from
numba's on-disk cache (milliseconds). Both happen under numba's global
compiler lock, whose events this module listens to, so :func:`seconds` is the
wall time spent acquiring kernels, and :class:`swarmphys.Simulation` subtracts
it from ``wall_time``: a reported speed is the simulator's, never the compiler's.

Where the cache goes is numba's choice: ``__pycache__`` beside the sources when
that folder is writable, else a per-user folder (``~/.cache/numba`` on Linux),
or ``NUMBA_CACHE_DIR`` when set (see docs/notes/performance.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import contextmanager

from numba.core import event

_state = {"depth": 0, "start": 0.0, "seconds": 0.0, "compiled": 0}
_on_compile: list[Callable[[], None]] = []


class _LockWatch(event.Listener):
    """Outermost holds of the compiler lock (it is re-entrant: nested compiles nest)."""

    def on_start(self, ev) -> None:
        if _state["depth"] == 0:
            _state["start"] = time.perf_counter()
        _state["depth"] += 1

    def on_end(self, ev) -> None:
        _state["depth"] -= 1
        if _state["depth"] == 0:
            _state["seconds"] += time.perf_counter() - _state["start"]


class _CompileWatch(event.Listener):
    """Cache misses: numba raises ``numba:compile`` only when it really compiles."""

    def on_start(self, ev) -> None:
        _state["compiled"] += 1
        hooks = list(_on_compile)
        _on_compile.clear()
        for hook in hooks:
            hook()

    def on_end(self, ev) -> None:
        pass


event.register("numba:compiler_lock", _LockWatch())
event.register("numba:compile", _CompileWatch())


def seconds() -> float:
    """Wall time, s, this process has spent compiling or loading kernels so far
    (``time.perf_counter`` seconds; a lock held right now counts up to now)."""
    held = time.perf_counter() - _state["start"] if _state["depth"] else 0.0
    return _state["seconds"] + held


def compiled() -> int:
    """Functions numba compiled in this process (kernels and the numpy routines they use)."""
    return _state["compiled"]


@contextmanager
def on_compile(hook: Callable[[], None]):
    """Call ``hook()`` at the first compile inside the block, if any (e.g. to say so)."""
    _on_compile.append(hook)
    try:
        yield
    finally:
        if hook in _on_compile:
            _on_compile.remove(hook)
