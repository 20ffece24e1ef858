"""Signals raised only outside native callbacks (swarmphys.interrupts): a Ctrl-C that
lands in pymunk's collision callbacks or cffi finalizers, or in numba's calls back into
Python, waits until Python code can take it."""

import signal
import subprocess
import sys
import time

import pytest
from ctrl_c_helpers import ctrl_c_loop

from swarmphys.interrupts import deferring, in_callback


def _frame_in(module: str):
    """A frame of a function defined in the module named ``module``."""
    space = {"__name__": module, "sys": sys}
    exec("def here():\n    return sys._getframe()\n", space)
    return space["here"]()


def test_a_frame_called_back_from_native_code_is_recognised():
    assert in_callback(_frame_in("pymunk._callbacks"))
    assert in_callback(_frame_in("pymunk"))
    assert in_callback(_frame_in("numba.core.serialize"))
    assert not in_callback(_frame_in("pymunkish"))
    assert not in_callback(_frame_in("numba.core.dispatcher"))
    assert not in_callback(sys._getframe())
    space = {"__name__": "pymunk.space", "sys": sys}   # our code, called from pymunk's
    exec("def outer(f):\n    return f()\n", space)
    assert in_callback(space["outer"](sys._getframe))


def test_a_deferred_signal_runs_its_handler_at_the_next_chance_outside():
    ran = []
    handler = deferring(lambda signum, frame: ran.append(signum))
    previous = signal.signal(signal.SIGUSR1, handler)
    try:
        handler(signal.SIGUSR1, _frame_in("pymunk._callbacks"))
        assert ran == []                 # not inside the callback
        deadline = time.monotonic() + 5
        while not ran and time.monotonic() < deadline:
            time.sleep(0.001)            # sent again; its handler runs here, outside
        assert ran == [signal.SIGUSR1]
        handler(signal.SIGUSR1, sys._getframe())
        assert ran == [signal.SIGUSR1] * 2   # outside a callback: at once
    finally:
        signal.signal(signal.SIGUSR1, previous)


def _main_seeing_handlers(monkeypatch) -> dict:
    """``cli.main`` on a command that records the SIGINT and SIGTERM handlers it runs
    under; returns that record (filled by the call)."""
    from swarmphys import cli

    seen = {}

    def command(args):
        seen.update({s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)})

    monkeypatch.setattr(cli, "_compile_notes", lambda name: __import__("contextlib").nullcontext())
    parser = cli.build_parser()
    args = parser.parse_args(["scenarios"])
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    monkeypatch.setattr(args, "func", command, raising=False)
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    return seen


def test_the_command_line_defers_ctrl_c_and_sigterm(monkeypatch):
    from swarmphys import cli

    seen = _main_seeing_handlers(monkeypatch)
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    assert cli.main([]) == 0
    assert seen[signal.SIGINT].handler is signal.default_int_handler
    assert seen[signal.SIGTERM].handler.func is cli._terminate
    assert {s: signal.getsignal(s) for s in before} == before   # given back


def test_the_command_line_keeps_an_ignored_ctrl_c_and_a_callers_handler(monkeypatch):
    """A SIGINT the process inherited ignored (a background job of a shell script) stays
    ignored; a caller's own handler (``main`` called in process) is the one deferred."""
    from swarmphys import cli

    seen = _main_seeing_handlers(monkeypatch)

    def mine(signum, frame):
        raise RuntimeError("the caller's")

    before = signal.getsignal(signal.SIGINT)
    try:
        for handler in (signal.SIG_IGN, mine):
            signal.signal(signal.SIGINT, handler)
            assert cli.main([]) == 0
            got = seen[signal.SIGINT]
            assert got is signal.SIG_IGN if handler is signal.SIG_IGN else got.handler is mine
            assert signal.getsignal(signal.SIGINT) is handler
    finally:
        signal.signal(signal.SIGINT, before)


CTRL_C_WHILE_BUILDING_AND_RUNNING = ctrl_c_loop(
    "from swarmphys import Simulation, load_scenario\n"
    "from swarmphys.interrupts import deferring\n"
    "signal.signal(signal.SIGINT, deferring(signal.default_int_handler))\n"
    "sc = load_scenario(sys.argv[1], sys.argv[2:])", "Simulation(sc).run()", 40, 2)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", [
    ("square9",),
    ("paper/calibrated_kinematic", "behaviors.avoid_collision.weight=1",
     "behaviors.move_to_goal.weight=0.3")])
def test_ctrl_c_while_simulations_are_built_and_run_is_never_lost_or_a_crash(scenario):
    """40 SIGINTs at random moments of building and running Simulations (rigid bodies
    on the small step; the kinematic twin's compiled run, whose Simulations still build
    pymunk spaces): every one is a KeyboardInterrupt, none is swallowed by a pymunk
    callback ("Exception ignored"), and the process does not crash. With Python's own
    handler, 60 such Ctrl-Cs lost one on square9 and crashed the kinematic loop
    (``Segmentation fault`` in pymunk's body finalizer) in 2 of 2 tries."""
    proc = subprocess.run([sys.executable, "-X", "faulthandler", "-c",
                           CTRL_C_WHILE_BUILDING_AND_RUNNING, *scenario],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Exception ignored" not in proc.stderr, proc.stderr[-2000:]
    assert eval(proc.stdout.strip().splitlines()[-1]) == {"KeyboardInterrupt": 40}
