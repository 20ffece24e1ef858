"""Compiling the kernels is said once and never timed as simulation (swarmphys.core.jit)."""

import time
from pathlib import Path

import numpy as np
from numba import njit

from swarmphys import Simulation, load_scenario
from swarmphys.cli import COMPILING, main
from swarmphys.core import jit

ROOT = Path(__file__).resolve().parent.parent


def fresh_kernel():
    """A kernel numba has never seen (no cache): calling it compiles, ~0.1 s or more."""

    @njit
    def kernel(a):
        out = np.empty_like(a)
        for i in range(a.shape[0]):
            for j in range(a.shape[1]):
                out[i, j] = np.sqrt(abs(a[i, j])) * 0.0
        return out.sum() + np.median(a) * 0.0 + np.linalg.norm(a) * 0.0

    return kernel


def compiling_during_steps(sim: Simulation) -> None:
    """Make the run's first sensing compile a fresh kernel, as a first run on a machine does."""
    sense, kernel = sim.sense, fresh_kernel()

    def sense_and_compile(idx, pos):
        kernel(pos)
        return sense(idx, pos)

    sim.sense = sense_and_compile


def test_wall_time_leaves_out_compiling():
    sc = load_scenario(ROOT / "scenarios" / "square9.yaml", ["max_steps=20"])
    Simulation(sc).run()  # the shipped kernels: loaded or compiled outside the timing
    sim = Simulation(sc)
    compiling_during_steps(sim)
    k0, t0 = jit.seconds(), time.perf_counter()
    sim.run()
    elapsed, spent = time.perf_counter() - t0, jit.seconds() - k0
    assert sim.steps == 20
    assert spent > 0.05                     # the fresh kernel was compiled in the run...
    assert sim.wall_time < elapsed - 0.9 * spent   # ...and not counted as its time
    assert sim.wall_time > 0


def test_a_command_that_compiles_says_so_once(capsys, monkeypatch):
    made = []
    original = Simulation.__init__

    def init(self, *args, **kwargs):
        original(self, *args, **kwargs)
        compiling_during_steps(self)
        made.append(self)

    monkeypatch.setattr(Simulation, "__init__", init)
    code = main(["run", str(ROOT / "scenarios" / "square9.yaml"), "--headless", "--quiet",
                 "--set", "max_steps=5"])
    out, err = capsys.readouterr()
    assert code == 0 and len(made) == 1
    assert err.splitlines() == [COMPILING]
    monkeypatch.undo()
    assert main(["run", str(ROOT / "scenarios" / "square9.yaml"), "--headless", "--quiet",
                 "--set", "max_steps=5"]) == 0
    assert capsys.readouterr().err == ""    # kernels already there: nothing to say
