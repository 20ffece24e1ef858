"""The Optuna storage of ``swarmphys calibrate``, inspected read-only before Optuna opens it.

Optuna creates its tables in any SQLite file it is given, so a user's own database
named by mistake would be altered, and a random or damaged file ends in a long
SQLAlchemy traceback. :func:`check_storage` opens an existing file with SQLite's
``immutable`` flag (no lock, no journal, no write) and accepts only an empty file, an
SQLite database with no tables, or one that holds Optuna's tables; anything else is
one :class:`UsageError` line and the file is left byte for byte as it was.
"""

from __future__ import annotations

import os
import sqlite3
import stat
from contextlib import closing
from pathlib import Path

from ...errors import UsageError
from ...output import files as output

DEFAULT_FILE = "study.db"
"""The study's file in the output folder when ``--storage`` is not given."""
SQLITE_MAGIC = b"SQLite format 3\x00"
OPTUNA_TABLES = frozenset({"studies", "trials", "version_info"})
"""Tables every Optuna RDB storage has (optuna.storages._rdb.models)."""


JOURNAL = "journal:"
"""``--storage journal:FILE``: Optuna's JournalStorage on a file (``calibrate --jobs``)."""


def _check_journal(path: str) -> None:
    """A journal file is new (its folder must take files) or a regular file."""
    try:
        st = os.stat(os.path.realpath(path))
    except FileNotFoundError:
        output.check(path, "--storage")
        return
    except OSError as e:
        raise UsageError(f"--storage {path}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"--storage {path}: is {_kind(st)}, expected an Optuna journal file "
                         "or a new file; it is left untouched")


def storage_url(storage: str | None, out: str | os.PathLike) -> str:
    """The storage as Optuna's URL: ``storage`` when it is one, else an sqlite file."""
    if storage is None:
        return f"sqlite:///{(Path(out) / DEFAULT_FILE).resolve()}"
    return storage if "://" in storage else f"sqlite:///{Path(storage).resolve()}"


def storage_file(storage: str | None, out: str | os.PathLike) -> str | None:
    """The file an sqlite storage lives in (None for other databases and ``:memory:``)."""
    if storage is None:
        return os.path.join(os.fspath(out), DEFAULT_FILE)
    if storage.startswith(JOURNAL):
        return storage[len(JOURNAL):]
    if "://" not in storage:
        return storage
    if not storage.startswith("sqlite:///"):
        return None
    path = storage[len("sqlite:///"):].split("?", 1)[0]
    return path if path and path != ":memory:" else None


def label(storage: str | None) -> str:
    """How the command line names the storage."""
    return "--storage" if storage is not None else "--out"


def _kind(st: os.stat_result) -> str:
    mode = st.st_mode
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def check_storage(storage: str | None, out: str | os.PathLike) -> None:
    """Refuse (one line, nothing touched) a storage file that is not an Optuna study."""
    path = storage_file(storage, out)
    if path is None:
        return
    if storage is not None and storage.startswith(JOURNAL):
        _check_journal(path)
        return
    what = f"{label(storage)} {path}"
    expected = "expected an Optuna study (an SQLite file) or a new file; it is left untouched"
    real = os.path.realpath(path)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        if storage is not None:  # a new study: its folder must take files (--out's is made)
            output.check(path, label(storage))
        return
    except OSError as e:
        raise UsageError(f"{what}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise UsageError(f"{what}: is {_kind(st)}, {expected}")
    if st.st_size == 0:
        return  # SQLite reads an empty file as an empty database: a new study
    try:
        with open(real, "rb") as fh:
            head = fh.read(len(SQLITE_MAGIC))
    except OSError as e:
        raise UsageError(f"{what}: cannot read: {e.strerror}") from None
    if head != SQLITE_MAGIC:
        raise UsageError(f"{what}: not an SQLite database, {expected}")
    try:
        with closing(sqlite3.connect(f"{Path(real).as_uri()}?immutable=1", uri=True)) as db:
            check = db.execute("PRAGMA quick_check").fetchone()[0]
            tables = sorted(r[0] for r in db.execute(
                "SELECT name FROM sqlite_master WHERE type = 'table'"))
    except sqlite3.DatabaseError as e:
        raise UsageError(f"{what}: a damaged or truncated SQLite file ({e}), "
                         f"{expected}") from None
    if check != "ok":
        raise UsageError(f"{what}: a damaged SQLite file ({check}), {expected}")
    if tables and not OPTUNA_TABLES <= set(tables):
        shown = ", ".join(tables[:6]) + (", …" if len(tables) > 6 else "")
        raise UsageError(f"{what}: an SQLite database that is not an Optuna study (its "
                         f"tables: {shown}), {expected}")
