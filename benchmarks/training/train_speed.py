"""Training speed of ALL(PPO) on empty5x5: seconds and frames until solved, frames/s, and the
zero-shot living20 coverage of the policy (3 sampled episodes; greedy beside it). One JSON
line per seed, then the medians.

``frames_per_s`` is end to end (collection, update, MLflow logging) over a fixed budget
of 400k frames without greedy checks, so start-up does not dominate it.

Solved = a greedy evaluation (checked every iteration) cleans the map within 26 steps on
average (the optimum is 24). Usage: ``python benchmarks/training/train_speed.py [--seeds 0 1 2]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402

from components.env.maps.loader import load_map  # noqa: E402
from components.planners.policy import PolicyPlanner  # noqa: E402
from pipeline.evaluate import evaluate_map  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402
from pipeline.train import train  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def _train(seed: int, tmp: Path, overrides: list[str]) -> tuple[dict, object]:
    # the literal reading's setting (empty5x5, fixed start, raw DNUT offset): a solve is defined there
    base = [f"seed={seed}", "+experiment=paper_literal", "train.max_seconds=120", "train.progress=false", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"train.checkpoint_dir={tmp}/ckpt"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=base + overrides)
    result = train(cfg)
    result["tracker"].finish()
    return result["summary"], cfg


def run_seed(seed: int, tmp: Path, extra: list[str]) -> dict:
    """Time to solve (greedy check every iteration), then a fixed budget for frames/s."""
    s, cfg = _train(seed, tmp, ["train.target_steps=26", "train.eval_every=1", "train.frames=1000000", *extra])
    steady, _ = _train(seed, tmp, ["train.frames=400000", "train.eval_every=0", "tracking.run_suffix=-steady",
                                   *extra])
    gmap = load_map("living20")
    zero_shot = {}
    for mode in ("sample", "greedy"):
        torch.manual_seed(seed)
        doc = evaluate_map(gmap, {"policy": PolicyPlanner.from_checkpoint(s["checkpoint"], mode=mode)},
                           env=load_settings(cfg).env.with_start("fixed"), episodes=3, max_steps=50 * gmap.reachable_tiles, echo=None)
        zero_shot[mode] = doc["planners"][0]
    policy = zero_shot["sample"]
    return {"bench": "train_speed", "seed": seed, "solved": s["solved_at_s"] is not None,
            "seconds_to_solve": s["solved_at_s"], "frames_to_solve": s["solved_at_frames"],
            "frames_per_s": round(steady["frames"] / steady["wall_s"], 1), "living20_coverage": policy["coverage"],
            "living20_cleaned_all": policy["cleaned_all"], "living20_distance_m": round(policy["distance_m"], 1),
            "living20_coverage_greedy": zero_shot["greedy"]["coverage"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("overrides", nargs="*", help="extra key=value config overrides")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            row = run_seed(seed, Path(tmp), args.overrides)
            rows.append(row)
            print(json.dumps(row), flush=True)
    solved = [r["seconds_to_solve"] for r in rows if r["solved"]]
    print(json.dumps({
        "bench": "train_speed", "seeds": len(rows), "solved": len(solved),
        "median_seconds_to_solve": statistics.median(solved) if len(solved) == len(rows) else None,
        "median_frames_to_solve": statistics.median(r["frames_to_solve"] for r in rows if r["solved"])
        if solved else None,
        "median_frames_per_s": statistics.median(r["frames_per_s"] for r in rows),
        "median_living20_coverage": statistics.median(r["living20_coverage"] for r in rows),
    }), flush=True)


if __name__ == "__main__":
    main()
