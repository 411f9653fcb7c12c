"""Frames/s of the training loop against collector workers: ``single``, ``sync``, ``async``, ``ray``.

Usage: ``python benchmarks/training/collector_scaling.py [--recipe default|cleaner]
[--modes single sync async ray] [--workers 1 2 4] [--iterations 10] [--rounds 2]``.

Each case (mode, workers) runs in a fresh process: the recipe's env and PPO trainer
(``pipeline.build``; no MLflow, no greedy checks), its collector (``train.collector``,
``train.workers``), and ``train_loop`` for ``--iterations`` updates. Per case one JSON line:
``frames_per_s`` (steady: the frames of the iterations after the first over their time),
``start_s`` (the workers' start: processes or Ray actors, their envs), ``wait_share`` (the
loop's time spent waiting for batches), ``policy_lag_mean``. The cases run in turn, round
after round, so the machine's load falls on all alike; the summary line per mode gives
the median ``frames_per_s`` per worker count, ``efficiency`` (frames/s over N times the
mode's one-worker figure; ``single`` is the one-process loop of today) and ``speedup``
against ``single``, and ``stops_growing_at`` (the first worker count that adds under 5%).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
CONF = ROOT / "pipeline" / "conf"
RECIPES = {"default": [], "cleaner": ["+experiment=cleaner", "train.warm_start=null"],
           "paper_literal": ["+experiment=paper_literal"]}


def run_case(recipe: str, mode: str, workers: int, iterations: int, extra: list[str] = ()) -> dict:
    """One case in this process: the loop's steady frames/s with ``mode`` and ``workers``."""
    import components  # noqa: F401  (before torch: the OpenMP wait policy)
    import torch
    from hydra import compose, initialize_config_dir

    from components.training.loop import LoopConfig, make_collector, train_loop
    from pipeline.build import elite_marker, make_env, make_trainer
    from pipeline.settings.load import load_settings
    from pipeline.train.workers import start_collection

    with tempfile.TemporaryDirectory() as tmp, initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=[*RECIPES[recipe], f"train.collector={mode}", f"train.workers={workers}",
                                           "train.progress=false", f"train.checkpoint_dir={tmp}", *extra])
        settings = load_settings(cfg)
        torch.manual_seed(settings.seed)
        env = make_env(settings, settings.maps, seed=settings.seed)
        trainer = make_trainer(settings, env)
        batch = trainer.frames_per_batch
        started = time.perf_counter()
        collection = start_collection(settings, trainer)
        start_s = time.perf_counter() - started
        collector = _Timed(collection if collection is not None else make_collector(env, trainer))
        stamps: list[float] = []
        waits: list[float] = []
        lags: list[float] = []

        def on_metrics(metrics: dict, frames: int) -> None:
            stamps.append(time.perf_counter())
            waits.append(collector.wait_s)
            lags.append(metrics.get("collect/policy_lag_mean", 0.0))

        config = LoopConfig(frames=batch * iterations, eval_every=0, progress=False, episodes=None,
                            collect_threads=settings.train.collect_threads, update_threads=settings.train.update_threads)
        try:
            train_loop(env, trainer, config, elite=elite_marker(settings, env), on_metrics=on_metrics,
                       collector=collector)
        finally:
            collector.inner.shutdown()
    steady = stamps[-1] - stamps[0]
    return {"bench": "collector_scaling", "recipe": recipe, "mode": mode, "workers": workers,
            "iterations": iterations, "frames_per_batch": batch,
            "frames_per_s": round(batch * (len(stamps) - 1) / steady, 1), "start_s": round(start_s, 2),
            "wait_share": round(sum(waits[1:]) / steady, 3),
            "policy_lag_mean": round(statistics.mean(lags[1:]), 3), "load": round(os.getloadavg()[0], 2)}


class _Timed:
    """A collector whose ``wait_s`` is the time its last batch took to come (the loop's wait)."""

    def __init__(self, inner) -> None:
        self.inner, self.wait_s = inner, 0.0

    @property
    def metrics(self) -> dict:
        return getattr(self.inner, "metrics", {})

    def __iter__(self):
        batches = iter(self.inner)
        while True:
            start = time.perf_counter()
            try:
                batch = next(batches)
            except StopIteration:
                return
            self.wait_s = time.perf_counter() - start
            yield batch


def _child(recipe: str, mode: str, workers: int, iterations: int, extra: list[str]) -> dict:
    cmd = [sys.executable, __file__, "--case", mode, str(workers), "--recipe", recipe, "--iterations", str(iterations),
           *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        return {"bench": "collector_scaling", "mode": mode, "workers": workers, "error": proc.stderr[-800:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def summarise(rows: list[dict], recipe: str) -> list[dict]:
    """Per mode: median frames/s per worker count, efficiency, speedup over single, where it stops growing."""
    fps: dict[tuple[str, int], float] = {}
    for key in {(r["mode"], r["workers"]) for r in rows if "frames_per_s" in r}:
        fps[key] = statistics.median(r["frames_per_s"] for r in rows if (r["mode"], r["workers"]) == key
                                     and "frames_per_s" in r)
    single = fps.get(("single", 1))
    out = []
    for mode in sorted({m for m, _ in fps}):
        counts = sorted(w for m, w in fps if m == mode)
        one = fps.get((mode, 1))
        table = {str(w): {"frames_per_s": fps[(mode, w)],
                          "efficiency": None if one is None else round(fps[(mode, w)] / (w * one), 3),
                          "speedup_vs_single": None if single is None else round(fps[(mode, w)] / single, 3)}
                 for w in counts}
        stops = next((w for a, w in zip(counts, counts[1:]) if fps[(mode, w)] < 1.05 * fps[(mode, a)]), None)
        out.append({"bench": "collector_scaling", "summary": True, "recipe": recipe, "mode": mode, "table": table,
                    "stops_growing_at": stops, "cores": os.cpu_count()})
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recipe", choices=sorted(RECIPES), default="default")
    parser.add_argument("--modes", nargs="+", default=["single", "sync", "async", "ray"])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--case", nargs=2, metavar=("MODE", "WORKERS"), help=argparse.SUPPRESS)
    parser.add_argument("overrides", nargs="*", help="extra key=value config overrides for every case")
    args = parser.parse_args()
    if args.case:
        print(json.dumps(run_case(args.recipe, args.case[0], int(args.case[1]), args.iterations, args.overrides)))
        return
    cases = [(m, w) for m in args.modes for w in ([1] if m == "single" else args.workers)]
    rows = []
    for _ in range(args.rounds):
        for mode, workers in cases:
            row = _child(args.recipe, mode, workers, args.iterations, args.overrides)
            rows.append(row)
            print(json.dumps(row), flush=True)
    for line in summarise(rows, args.recipe):
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
