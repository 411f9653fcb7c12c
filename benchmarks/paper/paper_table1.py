"""The paper's headline, measured: ALL(PPO) trained on 5x5 only, run zero-shot, against Zigzag.

For each seed it trains the main job's recipe (the root config: ``variant=all`` on the 5x5
training rooms, see ``docs/RESULTS.md``) at the paper's two budgets, 10,000 and 50,000
episodes, then plays each policy

- on ``living20`` by argmax (one episode) and by sampling (``--samples`` episodes);
- by argmax on every other built-in room and the 100 generated rooms of ``suite:test``
  (8-32 tiles a side), each against Zigzag on the same room.

Episodes are capped at 50 steps a reachable tile (the evaluation's default). It prints one
JSON line per seed and budget, then the medians over seeds with the issue's targets.
Usage: ``python benchmarks/paper/paper_table1.py [--seeds 0 1 2] [--rooms test|dev]
[--checkpoints A.pt ...] [--keep DIR] [key=value ...]`` (given checkpoints are scored as they
are, budget ``null``; ``--keep`` copies the trained ones to DIR; overrides change the training).
A full run (3 seeds, both budgets) takes about 15-20 minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import numpy as np  # noqa: E402
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.rooms import BUILTIN_ROOMS, load_room  # noqa: E402
from components.env.maps.suites import suite_rooms  # noqa: E402
from components.evaluation.batched_rooms import run_rooms  # noqa: E402
from components.planners.policy import PolicyPlanner  # noqa: E402
from components.planners.zigzag import ZigzagPlanner  # noqa: E402
from pipeline.train import train  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
PAPER_ROOM = "living20"
BUDGETS = (10_000, 50_000)
PER_TILE = 50


def train_recipe(seed: int, episodes: int, tmp: Path, overrides: list[str]) -> str:
    """Train the root config's recipe for ``episodes`` episodes; the checkpoint's path."""
    base = [f"seed={seed}", f"train.episodes={episodes}", "train.progress=false", "tracking.system_metrics=false",
            f"tracking.uri=sqlite:///{tmp}/mlflow.db", f"train.checkpoint_dir={tmp}/ckpt",
            f"tracking.run_suffix=-ep{episodes}"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=base + overrides)
    result = train(cfg)
    result["tracker"].finish()
    return result["summary"]["checkpoint"]


def play(planner, rooms: list, episodes: int = 1) -> list[list]:
    """Each room's episodes (cap: ``PER_TILE`` steps a reachable tile), all rooms in one batched env."""
    caps = [PER_TILE * r.reachable_tiles for r in rooms]
    env = CleaningEnv(list(rooms), len(rooms) * episodes, max_steps=max(caps), start="fixed", seed=0)
    return run_rooms(planner, env, caps)


def other_rooms(which: str) -> list:
    """The built-in rooms but ``living20``, then the generated rooms of ``suite:<which>``."""
    generated = [r for r in suite_rooms(which) if r.name.startswith("gen-")]
    return [load_room(n) for n in BUILTIN_ROOMS if n != PAPER_ROOM] + generated


def score(checkpoint: str, rooms: list, zigzag: list, zz20, samples: int, seed: int) -> dict:
    """The issue's figures of one policy."""
    greedy = PolicyPlanner.from_checkpoint(checkpoint, mode="greedy")
    g20 = play(greedy, [load_room(PAPER_ROOM)])[0][0]
    torch.manual_seed(seed)
    s20 = play(PolicyPlanner.from_checkpoint(checkpoint, mode="sample"), [load_room(PAPER_ROOM)], samples)[0]
    eps = [e[0] for e in play(greedy, rooms)]
    ratio = [e.distance_m / z.distance_m for e, z in zip(eps, zigzag) if e.cleaned_all]
    return {
        "living20_greedy": {"cleaned_all": g20.cleaned_all, "coverage": round(g20.coverage, 4),
                            "distance_m": round(g20.distance_m, 1), "rotations": g20.rotations,
                            "collisions": g20.collisions, "capped": g20.capped,
                            "distance_vs_zigzag": round(g20.distance_m / zz20.distance_m, 3),
                            "rotations_vs_zigzag": round(g20.rotations / zz20.rotations, 3)},
        "living20_sampled": {"episodes": samples, "cleaned": sum(e.cleaned_all for e in s20),
                             "coverage": round(float(np.mean([e.coverage for e in s20])), 4),
                             "distance_m": round(float(np.mean([e.distance_m for e in s20])), 1),
                             "rotations": round(float(np.mean([e.rotations for e in s20])), 1),
                             "collisions": round(float(np.mean([e.collisions for e in s20])), 1),
                             "distance_vs_zigzag": round(float(np.mean([e.distance_m for e in s20])) / zz20.distance_m, 3)},
        "rooms": {"rooms": len(eps), "cleaned": sum(e.cleaned_all for e in eps), "capped": sum(e.capped for e in eps),
                  "collisions": sum(e.collisions for e in eps),
                  "distance_vs_zigzag_median": round(statistics.median(ratio), 3) if ratio else None,
                  "rotations_vs_zigzag_median": round(statistics.median(
                      [e.rotations / max(z.rotations, 1) for e, z in zip(eps, zigzag) if e.cleaned_all]), 3)
                  if ratio else None},
    }


def _median(lines: list[dict], part: str, key: str) -> float | None:
    values = [line[part][key] for line in lines if line[part][key] is not None]
    return round(float(statistics.median(values)), 3) if values else None


def summary(lines: list[dict], budget: int | None, zz20) -> dict:
    """Medians over seeds at one budget, and the targets that need only that budget."""
    m = {f"{part}.{key}": _median(lines, part, key) for part, keys in (
        ("living20_greedy", ("cleaned_all", "coverage", "distance_m", "rotations", "collisions", "capped",
                             "distance_vs_zigzag", "rotations_vs_zigzag")),
        ("living20_sampled", ("cleaned", "distance_m", "rotations", "distance_vs_zigzag")),
        ("rooms", ("rooms", "cleaned", "capped", "collisions", "distance_vs_zigzag_median",
                   "rotations_vs_zigzag_median"))) for key in keys}
    samples = lines[0]["living20_sampled"]["episodes"]
    targets = {
        "living20_greedy_all_cleaned_no_collision_no_cap": m["living20_greedy.cleaned_all"] == 1
        and m["living20_greedy.collisions"] == 0 and m["living20_greedy.capped"] == 0,
        "living20_greedy_distance<=zigzag": m["living20_greedy.distance_m"] <= zz20.distance_m,
        "living20_greedy_rotations<=zigzag": m["living20_greedy.rotations"] <= zz20.rotations,
        "living20_sampled_all_cleaned": m["living20_sampled.cleaned"] == samples,
        "living20_sampled_distance<=1.1x_zigzag": m["living20_sampled.distance_vs_zigzag"] <= 1.1,
        "rooms_all_cleaned_none_capped": m["rooms.cleaned"] == m["rooms.rooms"] and m["rooms.capped"] == 0,
        "rooms_distance<=1.05x_zigzag": (m["rooms.distance_vs_zigzag_median"] or 99) <= 1.05,
    }
    return {"bench": "paper_table1", "summary": "median over seeds", "episodes": budget, "seeds": len(lines),
            "zigzag_living20": {"distance_m": round(zz20.distance_m, 1), "rotations": zz20.rotations},
            **m, "targets": targets}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--budgets", type=int, nargs="+", default=list(BUDGETS), help="episodes")
    parser.add_argument("--checkpoints", nargs="+", default=None, help="score these instead of training")
    parser.add_argument("--rooms", default="test", choices=["test", "dev"], help="suite of the generated rooms")
    parser.add_argument("--samples", type=int, default=3, help="sampled living20 episodes per policy")
    parser.add_argument("--keep", default=None, help="keep the trained checkpoints in this folder (to score "
                        "them again with --checkpoints)")
    parser.add_argument("overrides", nargs="*", help="config overrides for the training (key=value)")
    args = parser.parse_args()
    torch.set_num_threads(1)  # a few rows a step: threads only wait for each other
    rooms = other_rooms(args.rooms)
    zigzag = [e[0] for e in play(ZigzagPlanner(), rooms)]
    zz20 = play(ZigzagPlanner(), [load_room(PAPER_ROOM)])[0][0]
    by_budget: dict[int | None, list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        jobs = ([(None, s, c) for s, c in zip(args.seeds, args.checkpoints)] if args.checkpoints else
                [(b, s, None) for b in args.budgets for s in args.seeds])
        for budget, seed, ckpt in jobs:
            ckpt = ckpt or train_recipe(seed, budget, Path(tmp), args.overrides)
            if args.keep and budget is not None:
                kept = Path(args.keep) / f"s{seed}-ep{budget}.pt"
                kept.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(ckpt, kept)
                ckpt = str(kept)
            line = {"bench": "paper_table1", "seed": seed, "episodes": budget,
                    **score(ckpt, rooms, zigzag, zz20, args.samples, seed)}
            print(json.dumps(line), flush=True)
            by_budget.setdefault(budget, []).append(line)
    for budget, lines in by_budget.items():
        print(json.dumps(summary(lines, budget, zz20)), flush=True)
    if len(by_budget) > 1:
        low, high = min(b for b in by_budget if b), max(b for b in by_budget if b)
        lo, hi = summary(by_budget[low], low, zz20), summary(by_budget[high], high, zz20)
        print(json.dumps({"bench": "paper_table1", "budgets": [low, high],
                          "targets": {"more_episodes_not_worse": hi["rooms.cleaned"] >= lo["rooms.cleaned"]
                                      and hi["living20_greedy.coverage"] >= lo["living20_greedy.coverage"]}}))


if __name__ == "__main__":
    main()
