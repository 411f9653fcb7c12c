"""What asynchronous collection costs in learning: frames and seconds to solve, ``single`` against ``async``.

Usage: ``python benchmarks/training/async_learning.py [--seeds 0 1 2] [--workers 2]
[--cases single async:decoupled async:none]`` (``async:<train.lag_correction>``).

The literal reading's task (``+experiment=paper_literal``: empty5x5, fixed start), a greedy
check after every update, solved when it cleans the room within 26 steps (the optimum is
24), as ``train_speed.py``. One JSON line per run (``frames_to_solve``, ``seconds_to_solve``,
``policy_lag_mean``: the mean over the run's batches), the runs interleaved seed by seed;
the summary gives the median frames to solve per mode and ``frames_ratio``, async's over
single's per correction (the issue's bar: a lag correction is due above 1.10).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
from hydra import compose, initialize_config_dir  # noqa: E402

from pipeline.train import train  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def run(seed: int, case: str, workers: int, tmp: Path) -> dict:
    mode, _, correction = case.partition(":")
    lags: list[float] = []
    overrides = [f"seed={seed}", "+experiment=paper_literal", "train.target_steps=26", "train.eval_every=1",
                 "train.frames=1000000", "train.max_seconds=600", "train.progress=false", "train.eval_maps=[]",
                 "train.eval_planners=[]", f"train.collector={mode}", f"train.workers={workers}",
                 f"train.lag_correction={correction or 'none'}",
                 "tracking.system_metrics=false", "tracking.register_model=false",
                 f"tracking.uri=sqlite:///{tmp}/mlflow.db", f"train.checkpoint_dir={tmp}/ckpt"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides)
    result = train(cfg, on_metrics=lambda m, f: lags.append(m.get("collect/policy_lag_mean", 0.0)))
    result["tracker"].finish()
    s = result["summary"]
    return {"bench": "async_learning", "seed": seed, "case": case, "workers": workers if mode != "single" else 1,
            "solved": s["solved_at_frames"] is not None, "frames_to_solve": s["solved_at_frames"],
            "seconds_to_solve": s["solved_at_s"], "policy_lag_mean": round(statistics.mean(lags), 3),
            "load": round(os.getloadavg()[0], 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--cases", nargs="+", default=["single", "async:decoupled", "async:none"])
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            for case in args.cases:
                row = run(seed, case, args.workers, Path(tmp))
                rows.append(row)
                print(json.dumps(row), flush=True)
    medians = {}
    for case in args.cases:
        frames = [r["frames_to_solve"] for r in rows if r["case"] == case and r["solved"]]
        medians[case] = statistics.median(frames) if frames else None
    single = medians.get("single")
    ratios = {c: round(m / single, 3) for c, m in medians.items() if c != "single" and m and single}
    print(json.dumps({"bench": "async_learning", "summary": True, "median_frames_to_solve": medians,
                      "frames_ratio": ratios,
                      "solved": {c: sum(r["solved"] for r in rows if r["case"] == c) for c in args.cases}}))


if __name__ == "__main__":
    main()
