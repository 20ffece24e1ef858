"""Signals raised as exceptions only where Python code can take them.

CPython runs a signal's Python handler between two bytecodes of the main thread,
wherever they are, so a Ctrl-C's KeyboardInterrupt (or SIGTERM's
:class:`swarmphys.cli.Terminated`) can be raised inside Python code that native code
called back:

- pymunk's collision callbacks and its cffi finalizers (freeing a space, a body, a
  shape during garbage collection). cffi drops the exception there ("Exception ignored
  from cffi callback"), so the Ctrl-C is lost and the callback is left half done: a
  contact's bookkeeping skipped in a run that goes on and is reported, or a space half
  freed, which later crashed the process in pymunk's body finalizer (``Fatal Python
  error: Segmentation fault`` in ``freebody``, 2 of 2 loops of 60 random Ctrl-Cs
  while the kinematic twin's Simulations were built and run);
- numba's ``_numba_unpickle``, which a parallel kernel calls while it runs: the call
  comes out as a SystemError (:func:`swarmphys.jit.call`).

:func:`deferring` wraps a handler so that, inside such a callback, it does not run:
the signal is sent again :data:`RETRY_S` later, and the handler runs at the first
chance outside. The command line installs it for SIGINT and SIGTERM
(:func:`swarmphys.cli.main`), and a sweep's own Ctrl-C handler is wrapped too.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable

CALLBACK_MODULES = ("pymunk", "cffi", "numba.core.serialize")
"""Modules whose frames mean "called back from native code": a frame of one of them
(or of a submodule) anywhere on the stack defers the signal."""
RETRY_S = 0.001
"""How long a deferred signal waits before it is sent again, s."""


def in_callback(frame) -> bool:
    """Whether ``frame`` or a frame that called it belongs to :data:`CALLBACK_MODULES`."""
    while frame is not None:
        name = frame.f_globals.get("__name__", "")
        if any(name == m or name.startswith(m + ".") for m in CALLBACK_MODULES):
            return True
        frame = frame.f_back
    return False


def deferring(handler: Callable) -> Callable:
    """``handler`` (a ``signal.signal`` handler), run only outside native callbacks."""
    def deferred(signum, frame):
        if in_callback(frame):
            pid = os.getpid()
            timer = threading.Timer(RETRY_S, os.kill, (pid, signum))
            timer.daemon = True
            timer.start()
            return None
        return handler(signum, frame)

    deferred.handler = handler
    return deferred
