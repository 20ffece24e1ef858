"""Options and checks several subcommands share."""

from __future__ import annotations

import os

from ..errors import MissingDependencyError, UsageError


def add_scenario_options(p) -> None:
    p.add_argument("scenario", metavar="SCENARIO",
                   help="scenario YAML file, or a built-in name (swarmphys scenarios)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="K=V",
                   help="override a scenario key by dotted path, e.g. "
                        "behaviors.move_to_goal.weight=0.5 (repeatable)")
    p.add_argument("--seed", type=int, default=None, help="override the scenario's seed")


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
