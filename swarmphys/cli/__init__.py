"""The ``swarmphys`` command line. Each subcommand is a module here with
``add_parser(subparsers)`` that sets ``func(args) -> int`` as its handler.

Exit codes: 0 success, 2 bad input or usage, 1 failure inside the simulation.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import importlib
import os
import signal
import sys

from .. import __version__
from ..errors import ScenarioError, SimulationError, SwarmphysError, UsageError
from ..interrupts import deferring

COMMANDS = ["run", "render", "validate", "scenarios", "sweep", "summarize", "plot", "reproduce",
            "calibrate", "schema", "bench"]
"""Subcommand modules, in the order ``--help`` lists them."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's own usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="swarmphys", description=(
        "Physics-based 2D simulator of behavior-based robot swarms (pymunk)."))
    parser.add_argument("--version", action="version", version=f"swarmphys {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    from .common import add_logging_options

    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
        add_logging_options(sub.choices[name])
    return parser


COMPILING = ("compiling the simulator's kernels for this machine: once, numba caches them "
             "(not counted in the speed)")
"""Said on stderr when a command has to compile (a first run; :mod:`swarmphys.jit`)."""


def _say_compiling(pid: int) -> None:
    if os.getpid() == pid:  # not in a sweep's worker processes
        from .common import LOG, NOTICE

        LOG.log(NOTICE, COMPILING)


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, ``timeout``) raised as an interrupt, so that what a Ctrl-C
    cleans up (an output's temporary file, a sweep's pool) is cleaned up too."""


def _terminate(pid: int, signum: int, frame) -> None:
    if os.getpid() != pid:  # a forked worker: die as SIGTERM would have made it
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    raise Terminated


WITHOUT_KERNELS = ("scenarios",)
"""Commands that run no kernel: they start without importing numba (instant)."""


def _compile_notes(command: str):
    """The compile-time note and the kernels' mode for a command that may compile
    (:mod:`swarmphys.jit`); nothing (and no numba import) for one that cannot."""
    if command in WITHOUT_KERNELS:
        return contextlib.nullcontext()
    from .. import jit

    stack = contextlib.ExitStack()
    stack.enter_context(jit.on_compile(functools.partial(_say_compiling, os.getpid())))
    stack.enter_context(jit.kept_as_is())
    return stack


def main(argv: list[str] | None = None) -> int:
    from .common import configure_logging

    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.verbose, args.quiet)
    try:
        previous = {signal.SIGTERM: signal.signal(signal.SIGTERM, deferring(
                        functools.partial(_terminate, os.getpid())))}
        ctrl_c = signal.getsignal(signal.SIGINT)
        if callable(ctrl_c):   # Python's own or a caller's; an inherited SIG_IGN stays
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, deferring(ctrl_c))
    except ValueError:  # not the main thread: signals are not ours to handle
        previous = None
    try:
        with _compile_notes(args.command):
            return int(args.func(args) or 0)
    except (ScenarioError, UsageError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(f"simulation failed: {e}", file=sys.stderr)
        return 1
    except SwarmphysError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except Terminated:
        print("terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    finally:
        for signum, handler in (previous or {}).items():
            signal.signal(signum, handler)


if __name__ == "__main__":
    sys.exit(main())
