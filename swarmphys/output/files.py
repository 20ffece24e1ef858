"""Writing output files so that no output ever destroys anything.

Every file swarmphys writes goes through this module:

- a regular file, or a path that does not exist yet, is written to a
  temporary ``.swarmphys-*`` file in the same folder and renamed onto the path
  (``os.replace``) once complete: a reader never sees half a file, and a
  failed or interrupted write leaves any earlier file as it was. The
  temporary file is removed on every exit Python sees (an exception, Ctrl-C);
- anything else that exists (a device node such as ``/dev/null``, a FIFO) is
  written through in place, never replaced;
- a symlink is followed: its target is written by the rules above and the
  link stays a link;
- ``-`` and ``/dev/stdout`` (also ``/dev/fd/1``, ``/proc/self/fd/1``) mean this
  process's standard output, whatever it is (a terminal, a pipe, a redirected
  file): the bytes are written through file descriptor 1, never by path
  (:func:`is_stdout`). Whole files are written there once complete, journals
  as they go.

Journals that must survive ``kill -9`` (the events CSV, a sweep's results)
are written in place as they go (:func:`open_stream`). An output that cannot
be written raises :class:`OutputError` (exit 2), naming the option and path.
"""

from __future__ import annotations

import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from typing import IO

from ..errors import UsageError

TEMP_PREFIX = ".swarmphys-"


class OutputError(UsageError):
    """An output file cannot be written (permissions, full disk, not a folder, …)."""


STDOUT_NAMES = ("-", "/dev/stdout", "/dev/fd/1", "/proc/self/fd/1")
"""Output paths that mean standard output. ``/dev/stdout`` resolves to
``/proc/<pid>/fd/pipe:[…]`` when stdout is a pipe, a path nothing can be created
in: it is recognised by name instead."""


def is_stdout(path: str | os.PathLike | None) -> bool:
    """Whether an output path means this process's standard output."""
    return path is not None and os.fspath(path) in STDOUT_NAMES


def check_stdout(outputs: dict[str, str | os.PathLike | None]) -> bool:
    """Refuse two outputs on standard output (their bytes would interleave) and say
    whether one output goes there: the caller then prints its messages to stderr."""
    names = [k for k, v in outputs.items() if is_stdout(v)]
    if len(names) > 1:
        raise OutputError(f"{' and '.join(names)}: only one output can go to standard "
                          "output; give the others a file path")
    return bool(names)


def _label(path: str, what: str | None) -> str:
    return what or path


@contextmanager
def converted(what: str) -> Iterator[None]:
    """Turn an ``OSError`` of writing ``what`` into a one-line :class:`OutputError`.

    A broken pipe passes unchanged: the reader stopped reading (``| head``), the usual
    way a pipeline ends early, which the command line ends quietly."""
    try:
        yield
    except BrokenPipeError:
        raise
    except OSError as e:
        raise OutputError(f"{what}: cannot write: {e.strerror or e}") from None


def _stat(path: str) -> os.stat_result | None:
    try:
        return os.stat(path)
    except FileNotFoundError:
        return None


def _in_place(st: os.stat_result | None) -> bool:
    """Whether an existing output is written through rather than replaced."""
    return st is not None and not stat.S_ISREG(st.st_mode)


def _new_mode(st: os.stat_result | None) -> int:
    """The mode of the new file: the old file's, else what ``open()`` would create."""
    if st is not None:
        return stat.S_IMODE(st.st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def check(path: str | os.PathLike | None, option: str) -> None:
    """Fail before any work when ``path`` could not be written (exit 2)."""
    if path is None or is_stdout(path):
        return
    path = os.fspath(path)
    what = f"{option} {path}"
    target = os.path.realpath(path)
    try:
        st = _stat(target)
    except NotADirectoryError:
        raise OutputError(f"{what}: {_not_a_folder(target)} is not a folder") from None
    except OSError as e:
        raise OutputError(f"{what}: {e.strerror}") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{what}: is a directory, expected a file path")
    if st is not None and stat.S_ISSOCK(st.st_mode):
        raise OutputError(f"{what}: is a socket, expected a file path")
    if _in_place(st):
        return
    folder = os.path.dirname(target)
    if not os.path.lexists(folder):
        raise OutputError(f"{what}: folder {folder} does not exist")
    if not os.path.isdir(folder):
        raise OutputError(f"{what}: {folder} is not a folder")
    _probe(folder, what)


def _not_a_folder(path: str) -> str:
    """The first ancestor of ``path`` that exists but is not a folder."""
    parts = []
    while path != os.path.dirname(path):
        parts.append(path)
        path = os.path.dirname(path)
    for p in reversed(parts):
        if os.path.lexists(p) and not os.path.isdir(p):
            return p
    return os.path.dirname(path)


def _probe(folder: str, what: str) -> None:
    """Create and remove a file in ``folder``: ``access()`` says yes to root even in
    /proc or /sys, where creating a file fails; only trying tells."""
    try:
        fd, probe = tempfile.mkstemp(prefix=TEMP_PREFIX, dir=folder)
    except OSError as e:
        raise OutputError(f"{what}: cannot create files in {folder}: {e.strerror}") from None
    os.close(fd)
    os.unlink(probe)


def check_folder(path: str | os.PathLike, option: str) -> None:
    """Fail before any work when the output folder ``path`` cannot be created or used."""
    path = os.fspath(path)
    what = f"{option} {path}"
    parent = os.path.realpath(path)
    if os.path.lexists(parent) and not os.path.isdir(parent):
        raise OutputError(f"{what}: exists and is not a folder")
    while not os.path.lexists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise OutputError(f"{what}: {parent} is not a folder")
    _probe(parent, what)


def _same(a: str, b: str) -> bool:
    ra, rb = os.path.realpath(a), os.path.realpath(b)
    if ra == rb:
        return True
    try:
        return os.path.samefile(ra, rb)  # hard links
    except OSError:
        return False


def _replaced(path: str) -> bool:
    """Whether ``path`` names a file that writing would replace (regular or missing)."""
    try:
        return not _in_place(_stat(os.path.realpath(path)))
    except OSError:
        return True


Paths = Mapping[str, "str | os.PathLike | None"] | Iterable[
    "tuple[str, str | os.PathLike | None]"]
"""Named paths: a mapping, or ``(name, path)`` pairs when several share a name."""


def _named(paths: Paths | None) -> list[tuple[str, str]]:
    items = paths.items() if isinstance(paths, Mapping) else (paths or ())
    return [(name, os.fspath(path)) for name, path in items if path is not None]


def in_folder(option: str, folder: str | os.PathLike, names: Iterable[str]
              ) -> list[tuple[str, str]]:
    """The files ``names`` a command writes into its output ``folder``, as the pairs
    :func:`check_distinct` takes: one entry per file, all named by ``option``."""
    return [(option, os.path.join(os.fspath(folder), n)) for n in names]


def check_distinct(outputs: Paths, inputs: Paths | None = None) -> None:
    """Refuse an output on an input's path, or two outputs on one path (exit 2).

    Every command checks all its outputs against all its inputs here, before any
    work. Names are how the command line names each path (``"--report"``,
    ``"SCENARIO"``); pass ``(name, path)`` pairs (:func:`in_folder`) when several
    paths share a name, since a mapping keeps only one path per name.
    Device nodes and FIFOs may be shared: nothing is replaced there. Standard output
    is :func:`check_stdout`'s.
    """
    outs = [(name, path) for name, path in _named(outputs) if not is_stdout(path)]
    ins = _named(inputs)
    for i, (name, path) in enumerate(outs):
        if not _replaced(path):
            continue
        for other, source in ins:
            if _same(path, source):
                raise OutputError(f"{name} {path}: is the input {other} {source}; "
                                  "writing it would overwrite the input")
        for other, second in outs[:i]:
            if _same(path, second):
                raise OutputError(f"{name} {path}: is also the {other} output {second}; "
                                  "give each output its own path")


class Replacement:
    """A temporary file to write (:attr:`tmp`) that :meth:`commit` puts at ``path``;
    :meth:`discard` (or any exception in a ``with`` block) removes it instead.

    :attr:`tmp` has ``path``'s suffix (matplotlib, imageio and pygame choose the
    format by it). For a device node, a FIFO or standard output it lives in the
    system's temporary folder, and commit copies its bytes through ``path`` (file
    descriptor 1 for standard output).
    """

    def __init__(self, path: str | os.PathLike, what: str | None = None) -> None:
        path = os.fspath(path)
        self.what = _label(path, what)
        self._stdout = is_stdout(path)
        self.target = path if self._stdout else os.path.realpath(path)
        suffix = "" if self._stdout else os.path.splitext(path)[1]
        self._folder = None
        with converted(self.what):
            self._st = None if self._stdout else _stat(self.target)
            if self._stdout or _in_place(self._st):
                self._folder = tempfile.mkdtemp(prefix="swarmphys-")
                self.tmp = os.path.join(self._folder, "output" + suffix)
            else:
                fd, self.tmp = tempfile.mkstemp(prefix=TEMP_PREFIX, suffix=suffix,
                                                dir=os.path.dirname(self.target))
                os.close(fd)

    def commit(self) -> None:
        try:
            with converted(self.what):
                if self._stdout:
                    with open(self.tmp, "rb") as src:
                        _copy_to_stdout(src)
                elif self._folder is not None:
                    with open(self.tmp, "rb") as src, open(self.target, "wb") as dst:
                        shutil.copyfileobj(src, dst)
                else:
                    os.chmod(self.tmp, _new_mode(self._st))
                    os.replace(self.tmp, self.target)
        finally:
            self.discard()

    def discard(self) -> None:
        if self._folder is not None:
            shutil.rmtree(self._folder, ignore_errors=True)
        elif os.path.lexists(self.tmp):
            os.unlink(self.tmp)

    def __enter__(self) -> str:
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
            return
        self.discard()
        if issubclass(exc_type, OSError):
            raise OutputError(f"{self.what}: cannot write: {exc.strerror or exc}") from None


def _copy_to_stdout(src: IO[bytes]) -> None:
    """Copy ``src`` to standard output after what Python already buffered there."""
    import sys

    sys.stdout.flush()
    out = sys.stdout.buffer
    shutil.copyfileobj(src, out)
    out.flush()


def replacing(path: str | os.PathLike, what: str | None = None) -> Replacement:
    """``with replacing(path) as tmp:`` write ``tmp``; a clean exit puts it at ``path``."""
    return Replacement(path, what)


def write_file(path: str | os.PathLike, write: Callable[[str], None],
               what: str | None = None) -> None:
    """Call ``write(tmp_path)`` and put the result at ``path`` (see :func:`replacing`)."""
    with replacing(path, what) as tmp:
        write(tmp)


def write_text(path: str | os.PathLike, text: str, what: str | None = None) -> None:
    """Write ``text`` (UTF-8) to ``path`` (see :func:`replacing`)."""
    def write(tmp: str) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)

    write_file(path, write, what)


def open_stream(path: str | os.PathLike, mode: str = "w", what: str | None = None) -> IO:
    """Open a journal in place (text, UTF-8, no newline translation): rows written as they
    go stay on disk when the process is killed. Mode ``"w"`` empties an existing
    regular file, so open it only once every check has passed; a symlink is followed."""
    path = os.fspath(path)
    with converted(_label(path, what)):
        if is_stdout(path):  # fd 1 shared, not closed with the journal
            import sys

            sys.stdout.flush()
            return open(1, mode, encoding="utf-8", newline="", closefd=False)  # noqa: SIM115
        return open(path, mode, encoding="utf-8", newline="")  # noqa: SIM115 - the caller closes


@contextmanager
def locked(path: str | os.PathLike, what: str) -> Iterator[None]:
    """Hold an exclusive lock on the file ``path`` (created empty if missing) for the block;
    a second holder gets :class:`OutputError` at once, naming ``what``.

    ``flock`` rather than ``fcntl``/``lockf`` record locks: those are released when the
    process closes *any* descriptor of the file, which the journal's own reading and
    truncating do. Device nodes and FIFOs are not locked (nothing there can be
    doubled). Without ``fcntl`` (Windows) the block runs unlocked.
    """
    try:
        import fcntl
    except ImportError:
        yield
        return
    target = os.path.realpath(os.fspath(path))
    with converted(what):
        fd = None if _in_place(_stat(target)) else os.open(target, os.O_RDWR | os.O_CREAT,
                                                             0o666)
    if fd is None:
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputError(f"{what}: another sweep is writing this file now; wait for "
                              "it to finish, or choose another --out") from None
        yield
    finally:
        os.close(fd)
