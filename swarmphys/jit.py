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

**Stale caches.** numba checks a cached kernel against its own file only, so a
kernel that calls a kernel of another file would load its old machine code after
that file changed (numba's docs, "Caching Limitations"). Every kernel declared
here is therefore cached under a key that also holds :func:`kernel_digest`, the
SHA-256 of the text of every file of :data:`KERNEL_MODULES`: an edit to any of
them recompiles every kernel on its next use, whoever calls whom
(tests/core/test_jit.py edits a callee in a copy of the package and sees its caller
recompile). So the compiled arithmetic is written once, and callers in any kernel
file call it (:mod:`swarmphys.core.paths.whole_run`).

Every kernel is declared with :func:`kernel`, so :func:`interpret` can run them
all as their own Python source instead (``py_func``): the same IEEE-754 double
arithmetic, hence the same bits (tests/core/test_jit.py), for a first run
that would otherwise spend seconds compiling (:mod:`swarmphys.tools.warmup`).
With numba's ``NUMBA_DISABLE_JIT=1`` every kernel is its Python function from
the start (:func:`disabled`), and there is nothing to compile or cache.
"""

from __future__ import annotations

import hashlib
import os
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager

import numba
from numba.core import event
from numba.core.caching import FunctionCache

KERNEL_MODULES = ("behaviors.builtin", "core.paths.compiled_step",
                  "core.paths.poly_contact", "core.paths.small", "core.paths.whole_run",
                  "core.physics.bodies", "core.physics.closing", "core.physics.contacts",
                  "core.physics.drive", "core.physics.substeps", "core.records.metrics",
                  "core.simulation", "core.swarm.controller", "core.swarm.end_rules",
                  "core.swarm.goals", "core.swarm.leader", "envs._kernels",
                  "sensing.observations", "sensing.raycast")
"""Every module (under ``swarmphys.``) that declares kernels: the files of
:func:`kernel_digest` (tests/tools/test_warmup.py checks the list)."""

_digest: list[str] = []


def kernel_digest() -> str:
    """SHA-256 of the text of every file of :data:`KERNEL_MODULES` (computed once per
    process): part of every kernel's cache key."""
    if not _digest:
        from pathlib import Path

        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for name in KERNEL_MODULES:
            path = root.joinpath(*name.split(".")).with_suffix(".py")
            h.update(name.encode())
            h.update(path.read_bytes() if path.exists() else b"")
        _digest.append(h.hexdigest())
    return _digest[0]


class _KernelCache(FunctionCache):
    """numba's cache of one kernel, keyed also on :func:`kernel_digest`."""

    def _index_key(self, sig, codegen):
        return (*super()._index_key(sig, codegen), kernel_digest())

    def save_overload(self, sig, data):
        """numba's save under an exclusive lock of the folder's :data:`SAVE_LOCK`.

        numba writes each cache file whole (a temporary file, then ``os.replace``), but it
        reads a kernel's index, adds the new signature and writes the index back without a
        lock: two processes saving two signatures of one kernel at the same moment (test
        workers, sweep workers, the background warm-up beside a run) could both give theirs
        data file 1, and the index would then name the other one's machine code. The lock
        is POSIX's (``lockf``): a process forked during a save does not inherit it. Where
        there is no lock (Windows: no ``fcntl``; a file system that refuses locks, such as
        NFS without its lock daemon: ``ENOLCK``) numba saves unlocked, as before."""
        try:
            import fcntl
        except ImportError:
            return super().save_overload(sig, data)
        try:
            self._impl.locator.ensure_cache_path()
            fd = os.open(os.path.join(self._cache_path, SAVE_LOCK), os.O_RDWR | os.O_CREAT,
                         0o644)
        except OSError:   # numba's own save says why it cannot write there, as before
            return super().save_overload(sig, data)
        try:
            try:
                fcntl.lockf(fd, fcntl.LOCK_EX)
            except OSError:
                pass
            return super().save_overload(sig, data)
        finally:
            os.close(fd)


SAVE_LOCK = "swarmphys-save.lock"
"""The lock file, in each folder of numba's cache, that saves of a kernel hold."""

_state = {"depth": 0, "start": 0.0, "seconds": 0.0, "compiled": 0, "interpreting": False}
_on_compile: list[Callable[[], None]] = []
_kernels: dict[Callable, numba.core.registry.CPUDispatcher] = {}
"""Every kernel's Python function → its numba dispatcher."""
_ready: list[Callable[[], bool]] = []
"""While interpreting: the test :func:`poll` asks whether the compiled kernels are ready."""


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


def kernel(fn: Callable | None = None, *, inline: str | Callable = "never") -> Callable:
    """``numba.njit(cache=True)`` (never ``fastmath``: every operation rounds as the
    numpy or C it mirrors), registered so that :func:`interpret` can swap it for ``fn``.
    ``@kernel(inline="always")``: numba compiles its IR into each compiled caller (it
    is still written once). The compiled run's per-step kernels are inlined so, since
    numba counts a reference of every array argument at each call's start and end
    (two atomic operations an array); Python callers still get the compiled function
    (docs/notes/performance.md, "perf9's whole run, the second cut").

    ``@kernel(inline=into("f"))``: inlined into the compiled caller ``f`` only, called
    out of line by the others (each inlining compiles the kernel again, :func:`into`).

    Kernels call libm through numpy's spelling where CPython has its own code:
    ``np.hypot`` (libm's ``hypot`` compiled and interpreted) rather than
    ``math.hypot`` (CPython rounds differently from libm in ~0.6 % of calls).
    """
    if fn is None:
        return lambda f: kernel(f, inline=inline)
    compiled = fn if disabled() else numba.njit(cache=True, inline=inline)(fn)
    if not disabled():
        compiled._cache = _KernelCache(fn)   # the package-wide key of the module docstring
    _kernels[fn] = compiled
    return fn if _state["interpreting"] else compiled


def into(*callers: str) -> Callable:
    """An ``inline`` choice for :func:`kernel`: numba inlines the kernel into the
    compiled callers whose ``__qualname__`` is one of ``callers`` and calls it out of
    line from the others (numba's inline cost model, asked at each call it compiles).
    Inlining saves a call's reference counts but compiles the kernel again into each
    caller; this keeps a large kernel out of callers that are not hot."""
    def model(expr, caller, callee) -> bool:
        return caller.func_id.func_qualname in callers
    return model


def parallel_kernel(fn: Callable) -> Callable:
    """:func:`kernel` with ``parallel=True``: its ``prange`` loops spread over numba's
    threads (``NUMBA_NUM_THREADS``); interpreted, ``prange`` is ``range``."""
    compiled = fn if disabled() else numba.njit(cache=True, parallel=True)(fn)
    if not disabled():
        compiled._cache = _KernelCache(fn)
    _kernels[fn] = compiled
    return fn if _state["interpreting"] else compiled


prange = numba.prange
"""``numba.prange``, for the loops of :func:`parallel_kernel`."""


def call(fn: Callable, *args):
    """``fn(*args)`` for a long compiled call, with a Ctrl-C raised as itself.

    A :func:`parallel_kernel`'s machine code calls back into Python while it runs
    (``numba.core.serialize._numba_unpickle``, for its constants). A SIGINT handled in
    one of those calls leaves its KeyboardInterrupt set while the native code goes on,
    and CPython then raises ``SystemError("... returned a result with an exception
    set")``, caused, through one SystemError a callback, by the KeyboardInterrupt
    (measured: 26 of 60 Ctrl-Cs during ``run_batch``). That one is raised again, so
    Ctrl-C and SIGTERM (:class:`swarmphys.cli.Terminated`) stop cleanly; the result
    of the interrupted call is dropped."""
    try:
        return fn(*args)
    except SystemError as e:
        cause: BaseException | None = e
        while isinstance(cause, SystemError):
            cause = cause.__cause__
        if isinstance(cause, KeyboardInterrupt):
            raise cause from None
        raise


def disabled() -> bool:
    """numba's own switch ``NUMBA_DISABLE_JIT=1`` is on: every kernel is its Python
    function (a user debugging a kernel), with no dispatcher, cache or compile."""
    return bool(numba.config.DISABLE_JIT)


def kernels() -> dict[Callable, Callable]:
    """Every kernel declared so far: its Python function → its numba dispatcher."""
    return dict(_kernels)


def interpreting() -> bool:
    return _state["interpreting"]


def interpret(on: bool, ready: Callable[[], bool] | None = None) -> None:
    """Run every kernel as Python (on) or compiled (off) from the next call on.

    Rebinds the names of the kernels in every ``swarmphys`` module (kernels call
    each other and are called through module globals), so a run can switch
    between steps: both forms give the same bits. ``ready``: while interpreting,
    :func:`poll` switches back to the compiled kernels once ``ready()`` is true.
    """
    _ready[:] = [ready] if on and ready is not None else []
    if on == _state["interpreting"]:
        return
    swap = ({id(c): f for f, c in _kernels.items()} if on
            else {id(f): c for f, c in _kernels.items()})
    for name, module in list(sys.modules.items()):
        if name == "swarmphys" or name.startswith("swarmphys."):
            names = vars(module)
            for key, value in list(names.items()):
                new = swap.get(id(value))
                if new is not None:
                    names[key] = new
    _state["interpreting"] = on


def poll() -> None:
    """Between steps: leave the interpreter once the compiled kernels are ready."""
    if _ready and _ready[0]():
        interpret(False)


@contextmanager
def kept_as_is():
    """Restore on exit whether the kernels run compiled or interpreted."""
    was, ready = _state["interpreting"], list(_ready)
    try:
        yield
    finally:
        interpret(was)
        _ready[:] = ready
