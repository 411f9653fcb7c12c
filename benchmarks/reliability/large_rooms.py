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
- ``zigzag``: steps/s of ``ZigzagPlanner`` through the evaluation runner's step (the planner,
  the env step, the runner's tally and path record; a new episode when one ends) on the
  same rooms, after a warm-up round that builds the planner's path graph of the room.

Every case of a kind runs in turn within each repeat (median of the repeats), so their
ratios compare like with like on a shared machine. ``--base COMMIT`` adds the same cases with
``COMMIT``'s ``components`` (``benchmarks/_baseline.py``) to those turns, as ``tree: base``.
``--quick`` takes fewer, shorter repeats.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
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
    maps = importlib.import_module(f"{pkg.__name__}.env.maps.rooms")
    grid_map = importlib.import_module(f"{pkg.__name__}.env.maps.grid_map")
    out = {"living20": maps.load_room("living20")}
    for side in SIDES:
        out[f"open{side}"] = grid_map.GridMap(np.zeros((side, side), dtype=bool), (0, 0))
    return out


class _EnvCase:
    """One row of random actions through ``step_and_maybe_reset``."""

    def __init__(self, pkg: ModuleType, room) -> None:
        self.env = importlib.import_module(f"{pkg.__name__}.env.env").CleaningEnv(room, 1, max_steps=100_000, seed=0)
        self.actions = torch.randint(8, (256, 1), generator=torch.Generator().manual_seed(0))
        self.td, self.steps = self.env.reset(), 0

    def step(self) -> None:
        self.td["action"] = self.actions[self.steps % 256]
        _, self.td = self.env.step_and_maybe_reset(self.td)
        self.steps += 1


class _ZigzagCase:
    """``ZigzagPlanner`` through the evaluation runner's own step (``runner._step``: the planner,
    the env step, the tally and the path), a new episode whenever one ends."""

    def __init__(self, pkg: ModuleType, room) -> None:
        self.runner = importlib.import_module(f"{pkg.__name__}.evaluation.runner")
        self.path_array = importlib.import_module(f"{pkg.__name__}.evaluation.path_array")
        self.env = importlib.import_module(f"{pkg.__name__}.env.env").CleaningEnv(room, 1, max_steps=10**9)
        self.planner = importlib.import_module(f"{pkg.__name__}.planners.zigzag").ZigzagPlanner()
        self._episode()

    def _episode(self) -> None:
        self.td = self.env.reset()
        self.tally = self.runner._Tally(1, None, per_turn=self.env.rewards[3])
        if "reachable" in inspect.signature(self.tally.start).parameters:  # the T90/T99 milestones need it
            self.tally.start(self.td, self.env.bank.reachable.cpu().numpy()[self.td.get("map_id").cpu().numpy()])
        else:  # a base tree from before them
            self.tally.start(self.td)
        self.path = self.path_array.PathRecorder()

    def step(self) -> None:
        if not self.tally.alive.any():
            self._episode()
        self.td = self.runner._step(self.planner, self.env, self.td, self.tally, self.path)


def rates(cases: dict[tuple[str, str], object], repeats: int, seconds: float) -> dict[tuple[str, str], float]:
    """Median steps/s of every case, the cases in turn within each repeat (the first round warms up:
    compiled kernels, a planner's path graph of the room)."""
    out: dict[tuple[str, str], list[float]] = {key: [] for key in cases}
    with torch.no_grad():
        for rep in range(repeats + 1):
            for key, case in cases.items():
                steps, start = 0, time.perf_counter()
                while (elapsed := time.perf_counter() - start) < seconds or steps == 0:
                    for _ in range(10):
                        case.step()
                    steps += 10
                if rep:
                    out[key].append(steps / elapsed)
    return {key: statistics.median(r) for key, r in out.items()}


def print_rates(case: str, found: dict[tuple[str, str], float]) -> None:
    for (tree, name), rate in found.items():
        print(json.dumps({"bench": "large_rooms", "case": case, "tree": tree, "map": name, "n_envs": 1,
                          "steps_per_s": round(rate, 1), "vs_living20": round(rate / found[tree, "living20"], 3),
                          "target_vs_living20": 0.1 if case == "env" else None}), flush=True)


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
    for case, make in (("env", _EnvCase), ("zigzag", _ZigzagCase)):
        cases = {(tree, name): make(pkg, room) for tree, pkg in trees.items() for name, room in rooms(pkg).items()}
        print_rates(case, rates(cases, repeats, seconds))
        del cases


if __name__ == "__main__":
    main()
