"""The soak benchmark at CI size: respawns, laps, flat bookkeeping, streamed events."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from swarmphys import load_scenario
from swarmphys.core.simulation import Status
from swarmphys.tools.soak import RespawningSimulation, soak

ROOT = Path(__file__).resolve().parents[2]
SQUARE9 = ROOT / "tests" / "data" / "square9_v1.yaml"   # quick arrivals, no crashes


@pytest.mark.slow
def test_respawned_robots_come_back_at_their_start_as_active_robots():
    sim = RespawningSimulation(load_scenario(SQUARE9, ["target.radius=1.2"]), lap_steps=400)
    starts = sim.starts.copy()
    seen = False
    while sim.steps < 1500:
        before = sim.respawns
        sim.step()
        if sim.respawns > before:
            back = np.flatnonzero((sim.arrival_step < 0) & sim.world.in_world
                                  & np.all(np.isclose(sim.world.positions(), starts), axis=1))
            assert len(back) >= 1 and np.all(sim.status[back] == Status.ACTIVE)
            seen = True
    assert seen and sim.arrivals >= 2
    assert sim.end_reason is None  # neither the stall nor the end of the swarm stops it


def test_a_new_lap_starts_when_nobody_arrives_for_lap_steps():
    sim = RespawningSimulation(load_scenario(SQUARE9), lap_steps=50)
    starts = sim.starts.copy()
    for _ in range(200):
        sim.step()
    assert sim.laps == 4 and sim.arrivals == 0  # laps at steps 50, 100, 150, 200
    moved = np.hypot(*(sim.world.positions() - starts).T)
    assert np.all(moved <= 0.05 * np.sqrt(2) + 1e-12)  # back at the start, jittered


@pytest.mark.slow
def test_soak_streams_events_and_keeps_nothing_per_step(tmp_path):
    out = tmp_path / "ev.csv"
    result = soak(load_scenario(SQUARE9, ["target.radius=1.2"]), steps=3000, interval=1000,
                  events=str(out), lap_steps=500, log=lambda s: None)
    assert result["steps"] == 3000 and result["arrivals"] >= 4
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == result["events_written"]
    assert result["events_written"] == result["samples"][-1]["events"]
    assert [s["step"] for s in result["samples"]] == [0, 1000, 2000, 3000]


@pytest.mark.slow
def test_a_killed_soak_leaves_a_readable_events_file(tmp_path):
    out = tmp_path / "ev.csv"
    proc = subprocess.Popen([sys.executable, "-m", "swarmphys.tools.soak", str(SQUARE9),
                             "--steps", "1000000", "--events", str(out), "--lap-steps", "300"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            if out.exists() and len(out.read_text().splitlines()) > 5:
                break
            time.sleep(0.2)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    lines = out.read_text().splitlines()
    assert len(lines) > 5
    rows = list(csv.DictReader(lines[:-1]))  # the last line may be cut by the kill
    assert all(r["category"] in {"robot_robot", "robot_obstacle", "robot_wall"} for r in rows)
    assert all(int(r["step"]) >= 1 for r in rows)


@pytest.mark.slow
def test_dropped_events_are_still_counted_without_a_sink():
    sim = RespawningSimulation(load_scenario(SQUARE9), keep_events=False)
    for _ in range(2000):
        sim.step()
    total = sum(c["events"] for c in sim.collisions.counts().values())
    assert total > 0 and sim.collisions.events == []


def test_a_reset_soak_starts_its_laps_and_counts_over():
    sc = load_scenario(SQUARE9, ["target.radius=1.2", "max_steps=600"])
    sim = RespawningSimulation(sc, lap_steps=400)
    for _ in range(300):
        sim.step()
    assert sim.arrivals > 0
    sim.reset()
    assert (sim.arrivals, sim.respawns, sim.laps) == (0, 0, 0)
    for _ in range(300):
        sim.step()
    fresh = RespawningSimulation(sc, lap_steps=400)
    for _ in range(300):
        fresh.step()
    assert (sim.arrivals, sim.respawns, sim.laps) == (fresh.arrivals, fresh.respawns, fresh.laps)
    np.testing.assert_array_equal(sim.world.positions(), fresh.world.positions())


def test_a_new_lap_waits_a_whole_stall_window():
    """After a lap the robots stand still at their starts: that is not yet a stall.
    Laps come at most every 300 steps here (square9's stall window, and lap_steps),
    so 1,000 steps hold at most three."""
    sc = load_scenario(ROOT / "scenarios" / "square9.yaml")
    assert sc.stall.steps == 300
    sim = RespawningSimulation(sc, lap_steps=300)
    for _ in range(1000):
        sim.step()
    assert 1 <= sim.respawner.laps <= 3


def test_the_reset_soak_samples_memory_over_resets(tmp_path):
    """``--resets N``: N × (reset, one step), RSS sampled; the summary's numbers are
    those of its samples."""
    import json

    from swarmphys.tools.soak import main

    out = tmp_path / "resets.json"
    assert main(["square9", "--resets", "60", "--interval", "20", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["mode"] == "simulation" and r["resets"] == 60
    assert [s["resets"] for s in r["samples"]] == [0, 20, 40, 60]
    assert r["rss_mb_after_warmup"] == r["samples"][1]["rss_mb"]   # the first tenth: 6
    assert r["rss_growth_after_warmup_mb"] == r["rss_mb_end"] - r["rss_mb_after_warmup"]


@pytest.mark.slow
def test_the_event_heavy_soak_keeps_the_robots_colliding():
    """``--event-heavy``: many times the events of plain square9 (30 in its first 1,000
    steps, ~10 per 1,000 later)."""
    from swarmphys.tools.soak import EVENT_HEAVY

    plain = soak(load_scenario("square9"), steps=1000, interval=1000, events=None, log=lambda s: 0)
    heavy = soak(load_scenario("square9", EVENT_HEAVY), steps=1000, interval=1000, events=None,
                 log=lambda s: 0)
    assert heavy["steps"] == 1000 and heavy["events"] >= max(100, 4 * plain["events"])
