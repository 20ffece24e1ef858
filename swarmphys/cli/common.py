"""Options and checks several subcommands share.

The command line's grammar (docs/reference/command-line.md, "One grammar"): a
command's main output is ``-o``/``--out`` (``--output`` kept as an alias); the files
a run writes beside it are named by what they hold (``--report``, ``--events``,
``--trajectory``, ``--record``, ``--plot``); ``-`` names standard output;
``-q``/``--quiet`` and ``-v``/``--verbose`` on every command.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

from ..errors import MissingDependencyError, UsageError


def add_scenario_options(p) -> None:
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario YAML file, or a built-in name (swarmphys scenarios)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V",
                   help="override a scenario key by dotted path, e.g. "
                        "behaviors.move_to_goal.weight=0.5 (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    add_max_steps(p)


def add_max_steps(p) -> None:
    """``--max-steps N``: the same as ``--set max_steps=N``, in command-line order with
    the ``--set``s (the last one wins)."""
    p.add_argument("--max-steps", type=_positive(int), action=_SetKey, dest="overrides",
                   key="max_steps", metavar="N",
                   help="end each run after at most N steps (the same as --set max_steps=N)")


class _SetKey(argparse.Action):
    """Appends ``KEY=value`` to the ``--set`` overrides."""

    def __init__(self, option_strings, dest, key: str, **kwargs) -> None:
        self.key = key
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, value, option_string=None) -> None:
        items = list(getattr(namespace, self.dest, None) or [])
        setattr(namespace, self.dest, [*items, f"{self.key}={value}"])


def add_output_option(p, dest: str, *, help: str, metavar: str = "OUT", **kwargs) -> None:
    """The command's main output: ``-o``/``--out``, ``--output`` an alias."""
    p.add_argument("-o", "--out", "--output", dest=dest, metavar=metavar, help=help, **kwargs)


def add_logging_options(p) -> None:
    """``-q``/``--quiet`` and ``-v``/``--verbose``, on every command."""
    p.add_argument("-q", "--quiet", action="store_true",
                   help="only errors, warnings and the outputs asked for: no summary, "
                        "progress bar or notes on stderr")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="more detail on stderr: what is loaded and written (-vv: debug)")


LOG = logging.getLogger("swarmphys")
"""The command line's notes (info), warnings and details (debug), on stderr."""

NOTICE = 25
"""Between info and warning: why a run is slow (its kernels compile, or run
interpreted on a first run). Shown also with ``--quiet``: a silent minute of
compiling would look like a hang."""
logging.addLevelName(NOTICE, "NOTICE")


class _Stderr(logging.StreamHandler):
    """A handler that writes to whatever ``sys.stderr`` is when it writes (a test's
    capture, a redirected stream)."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


class _Format(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        text = record.getMessage()
        return f"warning: {text}" if record.levelno == logging.WARNING else text


def configure_logging(verbose: int = 0, quiet: bool = False) -> None:
    """Notes at the default level, only warnings and errors with ``quiet``, details
    with ``verbose``."""
    LOG.handlers[:] = [h for h in LOG.handlers if not isinstance(h, _Stderr)]
    handler = _Stderr()
    handler.setFormatter(_Format())
    LOG.addHandler(handler)
    LOG.propagate = False
    LOG.setLevel(NOTICE if quiet else logging.DEBUG if verbose else logging.INFO)


def add_recording_options(p) -> None:
    """--fps, --every, --size: how recordings (``run --record``, ``render``) are drawn."""
    p.add_argument("--fps", type=_positive(float), default=20.0,
                   help="frames per second of the recording (default: 20)")
    p.add_argument("--every", type=_positive(int), default=1, metavar="N",
                   help="draw every N-th step (plus step 0 and the last step; default: 1)")
    p.add_argument("--size", metavar="W[xH]", default=None,
                   help="frame size in pixels, each side 64 to 8192 (default: 800 wide, "
                        "height from the arena)")
    p.add_argument("--force", action="store_true",
                   help="write PNG frames into a folder that already holds files (frames "
                        "of an earlier recording that this one does not write are removed)")


def _positive(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not value > 0:
            import argparse

            raise argparse.ArgumentTypeError(f"expected a positive {kind.__name__}, got {text!r}")
        return value

    parse.__name__ = kind.__name__
    return parse


def missing_extra(command: str, needs: str, extra: str, e: ImportError
                  ) -> MissingDependencyError:
    """The exit-2 error of a subcommand run without the extra that installs what it
    ``needs``."""
    return MissingDependencyError(f"{command} needs {needs}: pip install "
                                  f"'swarmphys[{extra}]' ({e})")


def check_at_least(*checks: tuple[str, int | None, int]) -> None:
    """Fail before any run on the first ``(option, value, least)`` whose value is below
    ``least`` (None: the option was not given, its default applies)."""
    for option, value, least in checks:
        if value is not None and value < least:
            raise UsageError(f"{option} {value}: expected at least {least}")


def check_output_path(path: str | None, option: str) -> None:
    """Fail before any work when an output file could not be written."""
    from ..output.files import check

    check(path, option)


def has_display() -> bool:
    """Whether a window can be opened: X11/Wayland on Linux; assumed elsewhere."""
    import sys

    if os.environ.get("SDL_VIDEODRIVER") in ("dummy", "offscreen"):
        return False
    if sys.platform.startswith("linux") or "bsd" in sys.platform:
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def scenario_file(spec: str) -> str:
    """The file a scenario argument names (a path, or a built-in's file), for comparing
    it with the outputs; ``spec`` itself when it names neither (loading reports that)."""
    from ..errors import ScenarioError
    from ..spec.catalog import resolve

    try:
        return resolve(spec)
    except ScenarioError:
        return spec
