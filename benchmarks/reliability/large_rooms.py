"""Cost that grows with the room (issue 29): map loads, env steps and a planner on huge rooms.

Usage: ``python benchmarks/reliability/large_rooms.py [--quick] [--base COMMIT]``.

One JSON line per case:

- ``load``: ``load_map`` seconds per million tiles of maps written to a temporary folder:
  1000x1000 one-tile pockets (``'.#' * 500`` rows between wall rows: 250,000 parts), open
  1000x1000 and 3000x3000 text rooms, and the 3000x3000 room as MovingAI and as a ROS map
  (a 6000x6000-pixel PGM at 0.25 m) (the target: at most 2 s a million tiles);
- ``env``: steps/s of one ``CleaningEnv`` row (``N=1``, random actions,
  ``step_and_maybe_reset``) on ``living20``, open 1000x1000 and 3000x3000 rooms, the rooms
  taken in turn within each repeat, median of the repeats, and each one's ratio to
  ``living20`` (the target: at least 0.1 at 3000x3000);
- ``zigzag``: steps/s of ``ZigzagPlanner`` through the evaluation runner
  (``evaluate_planner``) on the same rooms: two capped episodes of ``S`` and ``S + D`` steps,
  ``D`` over their time difference (the one-off path graph of the room cancels out; a room
  cleaned within ``S`` steps: its whole episode), and the seconds of the short one
  (``first_s``, mostly that graph).

``--base COMMIT`` repeats ``env`` and ``zigzag`` with ``COMMIT``'s ``components``
(``benchmarks/_baseline.py``), in the same process and in turn, so the ratio compares like
with like on a shared machine. ``--quick`` takes fewer, shorter repeats.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import numpy as np  # noqa: E402
import torch  # noqa: E402

SIDES = (1000, 3000)


def write_maps(folder: Path) -> dict[str, Path]:
    """The three text maps of the ``load`` cases."""
    paths = {"pockets1000": folder / "pockets1000.txt"}
    rows = [".#" * 500 if r % 2 == 0 else "#" * 1000 for r in range(1000)]
    paths["pockets1000"].write_text("\n".join(rows) + "\n", encoding="utf-8")
    for side in SIDES:
        paths[f"open{side}"] = folder / f"open{side}.txt"
        paths[f"open{side}"].write_text(("." * side + "\n") * side, encoding="utf-8")
    side = SIDES[-1]  # the same open room in the other two formats
    paths[f"open{side}-movingai"] = folder / f"open{side}.map"
    paths[f"open{side}-movingai"].write_text(f"type octile\nheight {side}\nwidth {side}\nmap\n"
                                             + ("." * side + "\n") * side, encoding="utf-8")
    (folder / "open.pgm").write_bytes(f"P5\n{2 * side} {2 * side}\n255\n".encode() + bytes([254]) * (2 * side) ** 2)
    paths[f"open{side}-ros"] = folder / f"open{side}.yaml"
    paths[f"open{side}-ros"].write_text("image: open.pgm\nresolution: 0.25\n", encoding="utf-8")
    return paths


def bench_loads(paths: dict[str, Path]) -> None:
    from components.env.maps.loader import load_map

    load_map("empty5x5")  # compiled kernels from numba's cache, before any clock runs
    for name, path in paths.items():
        start = time.perf_counter()
        gmap = load_map(path)
        seconds = time.perf_counter() - start
        tiles = gmap.height * gmap.width
        print(json.dumps({"bench": "large_rooms", "case": "load", "map": name, "tiles": tiles,
                          "seconds": round(seconds, 3), "s_per_mtile": round(seconds / (tiles / 1e6), 3),
                          "target_s_per_mtile": 2.0}), flush=True)


def rooms(pkg: ModuleType) -> dict[str, object]:
    """``living20`` and the open rooms as ``pkg``'s GridMaps (today's ``components`` or a base commit's)."""
    maps = __import__(f"{pkg.__name__}.env.maps.rooms", fromlist=["load_room"])
    grid_map = __import__(f"{pkg.__name__}.env.maps.grid_map", fromlist=["GridMap"])
    out = {"living20": maps.load_room("living20")}
    for side in SIDES:
        out[f"open{side}"] = grid_map.GridMap(np.zeros((side, side), dtype=bool), (0, 0))
    return out


def env_rates(pkg: ModuleType, repeats: int, seconds: float) -> dict[str, float]:
    """Median steps/s of one row on every room, the rooms in turn within each repeat."""
    env_mod = __import__(f"{pkg.__name__}.env.env", fromlist=["CleaningEnv"])
    envs = {name: env_mod.CleaningEnv(room, 1, max_steps=100_000, seed=0) for name, room in rooms(pkg).items()}
    actions = torch.randint(8, (256, 1), generator=torch.Generator().manual_seed(0))
    tds = {name: env.reset() for name, env in envs.items()}
    rates: dict[str, list[float]] = {name: [] for name in envs}
    for rep in range(repeats + 1):  # the first round warms up
        for name, env in envs.items():
            td, steps, start = tds[name], 0, time.perf_counter()
            while (elapsed := time.perf_counter() - start) < seconds:
                for i in range(20):
                    td["action"] = actions[(steps + i) % 256]
                    _, td = env.step_and_maybe_reset(td)
                steps += 20
            tds[name] = td
            if rep:
                rates[name].append(steps / elapsed)
    return {name: statistics.median(r) for name, r in rates.items()}


def zigzag_rates(pkg: ModuleType, short: int, extra: int) -> dict[str, tuple[float, float]]:
    """Steps/s of the zigzag planner through the runner, and the short episode's seconds."""
    env_mod = __import__(f"{pkg.__name__}.env.env", fromlist=["CleaningEnv"])
    runner = __import__(f"{pkg.__name__}.evaluation.runner", fromlist=["evaluate_planner"])
    zigzag = __import__(f"{pkg.__name__}.planners.zigzag", fromlist=["ZigzagPlanner"])
    out = {}
    for name, room in rooms(pkg).items():
        times, steps = [], []
        for cap in (short, short + extra):
            start = time.perf_counter()
            result = runner.evaluate_planner(zigzag.ZigzagPlanner(), lambda n, c=cap: env_mod.CleaningEnv(
                room, n, max_steps=c), 1)
            times.append(time.perf_counter() - start)
            steps.append(result.episodes[0].steps)
        if steps[1] > steps[0]:
            out[name] = ((steps[1] - steps[0]) / max(times[1] - times[0], 1e-9), times[0])
        else:  # a room cleaned within the short cap: its whole episode
            out[name] = (steps[1] / times[1], times[0])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer, shorter repeats")
    parser.add_argument("--base", help="also time this commit's components (env and zigzag)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="large-rooms-") as tmp:
        bench_loads(write_maps(Path(tmp)))
    trees = {"today": components}
    if args.base:
        from benchmarks._baseline import load_components

        trees["base"] = load_components(args.base)
    repeats, seconds = (3, 0.5) if args.quick else (5, 1.0)
    short, extra = (100, 1000) if args.quick else (200, 3000)
    for tree, pkg in trees.items():
        rates = env_rates(pkg, repeats, seconds)
        for name, rate in rates.items():
            print(json.dumps({"bench": "large_rooms", "case": "env", "tree": tree, "map": name, "n_envs": 1,
                              "steps_per_s": round(rate, 1), "vs_living20": round(rate / rates["living20"], 3),
                              "target_vs_living20": 0.1}), flush=True)
        for name, (rate, first) in zigzag_rates(pkg, short, extra).items():
            print(json.dumps({"bench": "large_rooms", "case": "zigzag", "tree": tree, "map": name,
                              "steps_per_s": round(rate, 1), "first_s": round(first, 2)}), flush=True)


if __name__ == "__main__":
    main()
