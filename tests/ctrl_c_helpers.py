"""A subprocess script for the tests of Ctrl-C at random moments (tests/test_interrupts.py,
tests/core/test_jit.py): how each of many SIGINTs, sent while the same call runs, ended."""

from __future__ import annotations


def ctrl_c_loop(setup: str, call: str, count: int, seed: int) -> str:
    """Python source that runs ``setup``, then ``call`` once (its kernels loaded) and once
    timed, then ``count`` times, each with a SIGINT sent at a random moment of the timed
    span (``random.seed(seed)``) and a sleep of twice the span after it, so that every
    signal lands; prints how they ended: ``{"KeyboardInterrupt": n, "SystemError": n,
    "none": n}`` (only the outcomes seen)."""
    return f"""
import collections, os, random, signal, sys, threading, time
signal.signal(signal.SIGINT, signal.default_int_handler)   # whatever the parent ignored
{setup}
{call}
t0 = time.perf_counter(); {call}; span = time.perf_counter() - t0
random.seed({seed})
seen = collections.Counter()
for _ in range({count}):
    timer = threading.Timer(random.uniform(0, span),
                            lambda: os.kill(os.getpid(), signal.SIGINT))
    try:
        timer.start()
        {call}
        time.sleep(2 * span)
        seen["none"] += 1
    except KeyboardInterrupt:
        seen["KeyboardInterrupt"] += 1
    except SystemError:
        seen["SystemError"] += 1
    finally:
        timer.join()
print(dict(seen))
"""
