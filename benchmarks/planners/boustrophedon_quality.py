"""Boustrophedon decomposition against Zigzag and the lower bound, through the real env.

One JSON line per room (distance, rotations, collisions of boustrophedon, zigzag and
greedy; boustrophedon's cells, sweep direction and planning seconds), then one summary
line per group (``builtin``: living20, apartment24x32, office16x24; ``generated``: seeded
rooms of 8-32 tiles a side, furniture density 0-0.2, 0-5 inner walls, i.e. 1-6 sub-rooms)
with the median, 90th percentile and mean of distance/Zigzag, rotations/Zigzag and
distance/lower bound, and how many rooms were cleaned with zero collisions.

Usage: ``python benchmarks/planners/boustrophedon_quality.py [--rooms 50] [--seed0 70000]``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import numpy as np  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.generator import generate_room  # noqa: E402
from components.env.maps.grid_map import GridMap  # noqa: E402
from components.env.maps.rooms import load_room  # noqa: E402
from components.evaluation.runner import evaluate_planner  # noqa: E402
from components.planners.sweeps.boustrophedon import BoustrophedonPlanner  # noqa: E402
from components.planners.greedy import GreedyPlanner  # noqa: E402
from components.planners.zigzag import ZigzagPlanner  # noqa: E402

BUILTIN = ("living20", "apartment24x32", "office16x24")
RATIOS = ("distance_vs_zigzag", "rotations_vs_zigzag", "distance_vs_bound")


def generated_rooms(count: int, seed0: int) -> list[GridMap]:
    """``count`` rooms from seeds ``seed0 ...``: 8-32 a side, furniture 0-0.2, 1-6 sub-rooms."""
    rooms = []
    for seed in range(seed0, seed0 + count):
        rng = np.random.default_rng(seed)
        rooms.append(generate_room(rng, height=(8, 32), width=(8, 32), partitions=(0, 5),
                                   furniture_density=float(rng.uniform(0.0, 0.2)), name=f"generated-s{seed}"))
    return rooms


def measure(room: GridMap) -> dict:
    """One room's line: each planner's episode, boustrophedon's plan, and the ratios."""
    cap = 50 * room.reachable_tiles
    make = lambda n: CleaningEnv(room, n, max_steps=cap, seed=0)  # noqa: E731
    bcd = BoustrophedonPlanner(room.block_corner_cutting)
    t0 = time.perf_counter()
    episodes = {name: evaluate_planner(p, make, 1).episodes[0]
                for name, p in (("boustrophedon", bcd), ("zigzag", ZigzagPlanner()), ("greedy", GreedyPlanner()))}
    (plan,) = bcd.plans.values()
    line = {"bench": "boustrophedon_quality", "room": room.name, "size": [room.height, room.width],
            "reachable_tiles": room.reachable_tiles, "lower_bound_m": room.lower_bound_m,
            "cells": len(plan.cells), "lanes": "columns" if plan.axis == 1 else "rows"}
    for name, ep in episodes.items():
        line[name] = {"distance_m": round(ep.distance_m, 3), "rotations": ep.rotations,
                      "collisions": ep.collisions, "cleaned_all": ep.cleaned_all}
    b, z = episodes["boustrophedon"], episodes["zigzag"]
    line.update(distance_vs_zigzag=round(b.distance_m / z.distance_m, 4),
                rotations_vs_zigzag=round(b.rotations / max(z.rotations, 1), 4),
                distance_vs_bound=round(b.distance_m / max(room.lower_bound_m, 1e-9), 4),
                seconds=round(time.perf_counter() - t0, 2))
    return line


def summary(group: str, lines: list[dict]) -> dict:
    """Median, 90th percentile and mean of each ratio over ``lines``."""
    out = {"bench": "boustrophedon_quality", "summary": group, "rooms": len(lines),
           "clean_no_collision": sum(l["boustrophedon"]["cleaned_all"] and l["boustrophedon"]["collisions"] == 0
                                     for l in lines),
           "shorter_than_zigzag": sum(l["distance_vs_zigzag"] < 1.0 for l in lines)}
    for key in RATIOS:
        values = np.array([l[key] for l in lines])
        out[key] = {"median": round(float(np.median(values)), 4), "p90": round(float(np.percentile(values, 90)), 4),
                    "mean": round(float(values.mean()), 4)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rooms", type=int, default=50, help="generated rooms (default 50)")
    parser.add_argument("--seed0", type=int, default=70000, help="first generator seed (default 70000)")
    args = parser.parse_args()
    groups = {"builtin": [load_room(n) for n in BUILTIN], "generated": generated_rooms(args.rooms, args.seed0)}
    for group, rooms in groups.items():
        lines = []
        for room in rooms:
            lines.append(measure(room))
            print(json.dumps(lines[-1]), flush=True)
        print(json.dumps(summary(group, lines)), flush=True)


if __name__ == "__main__":
    main()
