"""Section 10 of ``swarmphys bench``: a 1000 × 1000 px ``arena.map`` loads in under a
second, and the lidar on it is at most 2× slower than on the same walls drawn as boxes."""

from __future__ import annotations

import numpy as np

from ...core.simulation import Simulation
from .common import CLOCK, _mark, _warm_up

MAP_PIXELS, MAP_ROOMS, MAP_WALL_PX, MAP_DOOR_PX = 1000, 10, 4, 24
"""The map benchmark's plan: 1000 × 1000 px at 1 cm, 10 × 10 rooms of 1 m, walls 4 px
thick, a 24 px door in the middle of every wall between two rooms."""


def _map_plan() -> tuple[np.ndarray, list[tuple[float, float, float, float]]]:
    """The benchmark's floor plan as pixels (row 0 the top; 0 = wall) and as the boxes
    a user would draw by hand, one per wall piece between doors (x0, y0, x1, y1) m."""
    n, room, t, door = MAP_PIXELS, MAP_PIXELS // MAP_ROOMS, MAP_WALL_PX, MAP_DOOR_PX
    img = np.full((n, n), 255, dtype=np.uint8)
    boxes = []
    res = 1.0 / room
    for k in range(1, MAP_ROOMS):
        a = k * room - t // 2
        for j in range(MAP_ROOMS):               # pieces between doors
            lo, hi = j * room, (j + 1) * room
            mid = (lo + hi) // 2
            for p0, p1 in ((lo, mid - door // 2), (mid + door // 2, hi)):
                img[a:a + t, p0:p1] = 0           # a horizontal wall (rows a..a+t)
                img[p0:p1, a:a + t] = 0           # a vertical wall (columns a..a+t)
                boxes.append((p0 * res, (n - a - t) * res, p1 * res, (n - a) * res))
                boxes.append((a * res, (n - p1) * res, (a + t) * res, (n - p0) * res))
    return img, boxes


def map_walls(quick: bool = False) -> dict:
    """Section 10: a 1000 × 1000 px map loads (decode, cut into boxes, validate, build
    the world) in under a second, and the lidar on it is at most 2× slower than on the
    same walls drawn as box obstacles; 1,000 robots, 10 per room, fast lidar."""
    import os
    import tempfile

    from PIL import Image

    from ...spec import maps
    from ...spec.loading import scenario_from_data

    img, boxes = _map_plan()
    room = 1.0
    pos = [[i * room + 0.2 + 0.15 * (k % 5), j * room + 0.35 + 0.3 * (k // 5)]
           for i in range(MAP_ROOMS) for j in range(MAP_ROOMS) for k in range(10)]
    base = {"name": "map_bench", "max_steps": 1000000, "stall": {"steps": 1000000},
            "robots": {"count": len(pos), "formation": {"type": "explicit", "positions": pos},
                       "radius": 0.05, "lidar": {"rays": 12, "range": 0.5}},
            "target": {"center": [5.5, 5.5], "radius": 0.1}}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "plan.png")
        Image.fromarray(img).save(path)
        _warm_up(scenario_from_data({**base, "arena": {"size": [10.0, 10.0]},
                                     "max_steps": 3}), "fast")
        maps._load.cache_clear()
        c = CLOCK()
        sc_map = scenario_from_data({**base, "arena": {"map": path, "resolution": 0.01}})
        t_load = CLOCK() - c
        c = CLOCK()
        sim_map = Simulation(sc_map)
        t_build = CLOCK() - c
        sc_box = scenario_from_data({**base, "arena": {"size": [10.0, 10.0]},
                                     "obstacles": [{"type": "box",
                                                    "center": [(a + c) / 2, (b + d) / 2],
                                                    "size": [c - a, d - b]}
                                                   for a, b, c, d in boxes]})
        c = CLOCK()
        sim_box = Simulation(sc_box)
        t_build_boxes = CLOCK() - c
        shapes = len(sc_map.arena.map_walls().rects)
    scans = 3 if quick else 20
    times = {}
    for label, sim in (("map", sim_map), ("boxes", sim_box)):
        idx = np.arange(sim.world.count)
        p = sim.world.positions()
        sim.lidar.scan(sim.world, idx, p)          # compile and cache the static shapes
        c = CLOCK()
        for _ in range(scans):
            readings = sim.lidar.scan(sim.world, idx, p)
        times[label] = (CLOCK() - c) / scans
        times[label + "_readings"] = readings
    a, b = times.pop("map_readings"), times.pop("boxes_readings")
    hit = np.isfinite(a) & np.isfinite(b)
    same = bool(np.array_equal(np.isfinite(a), np.isfinite(b)))
    diff = float(np.max(np.abs(a[hit] - b[hit]), initial=0.0))
    return {"pixels": MAP_PIXELS * MAP_PIXELS, "map_boxes": shapes, "drawn_boxes": len(boxes),
            "load_s": t_load, "build_s": t_build, "build_boxes_s": t_build_boxes,
            "robots": len(pos), "scans": scans,
            "map_scan_ms": 1000 * times["map"], "boxes_scan_ms": 1000 * times["boxes"],
            "ratio": times["map"] / times["boxes"], "same_hits": same,
            "largest_difference_m": diff}


def format_map(r: dict | None, t: dict) -> list[str]:
    """Section 10 of the table: maps from images."""
    if r is None:
        return []
    load = r["load_s"] + r["build_s"]
    return ["", f"10. maps: a {r['pixels']:,}-pixel PNG (1000 × 1000) becomes {r['map_boxes']:,} "
            f"boxes (the same walls by hand: {r['drawn_boxes']:,})",
            f"   load {r['load_s']:.3f} s + world {r['build_s']:.3f} s = {load:.3f} s "
            f"(target < {t['map_load_s']:.0f} s)  {_mark(load < t['map_load_s'])}; the world "
            f"with the drawn boxes builds in {r['build_boxes_s']:.3f} s",
            f"   lidar of {r['robots']:,} robots: {r['map_scan_ms']:.2f} ms on the map, "
            f"{r['boxes_scan_ms']:.2f} ms on the drawn boxes, ratio {r['ratio']:.2f} "
            f"(target ≤ {t['map_lidar']:.0f})  {_mark(r['ratio'] <= t['map_lidar'])}; "
            f"same rays hit {r['same_hits']}, readings within {r['largest_difference_m']:.1e} m"]
