"""What exact metric history after a kill costs, for the two ways the issue offers.

(b) checkpoint at every flush (what training does, pipeline/train_metrics.py): one extra
    checkpoint write (``torch.save`` + fsync + rename) every ``FLUSH_EVERY_S`` seconds;
    measured as the write's time for the default trainer and the cleaner recipe's, and as a
    share of the flush interval.
(a) drop what was logged past the checkpoint on resume: MLflow has no API that deletes metric
    points, so it is only possible by editing the store's tables (SQLite here; a tracking
    server offers no way at all). Measured as the SQL ``DELETE`` of the steps past a checkpoint
    on a store holding one run of ``--keys`` metrics x ``--steps`` steps, plus the rewrite of
    the run's latest values.

Prints one JSON line per measurement. Usage: ``python benchmarks/reliability/resume_cost.py``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
from hydra import compose, initialize_config_dir  # noqa: E402

from components.tracking.mlflow_run import FLUSH_EVERY_S  # noqa: E402
from components.training.run_state.checkpoint import rng_state, save_checkpoint  # noqa: E402
from components.training.loop import LoopState, loop_checkpoint  # noqa: E402
from pipeline.build import make_env, make_trainer  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def checkpoint_write_ms(overrides: list[str], tmp: Path, repeats: int) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides)
    settings = load_settings(cfg)
    env = make_env(settings, settings.maps, seed=0)
    trainer = make_trainer(settings, env)
    part = {**loop_checkpoint(trainer, LoopState()), "rng": rng_state(env.base_env._rng), "config": dict(settings.resolved),
            "outbox": [("perf/frames_per_s", 1.0, 0, i, i) for i in range(900)]}
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        path = save_checkpoint(tmp / "last.pt", part)
        times.append(1000 * (time.perf_counter() - t0))
    ms = statistics.median(times)
    return {"way": "b: checkpoint at every flush", "config": " ".join(overrides) or "defaults",
            "checkpoint_mib": round(path.stat().st_size / 2**20, 2), "write_ms_median": round(ms, 1),
            "share_of_flush_interval": round(ms / (1000 * FLUSH_EVERY_S), 5)}


def sqlite_delete_ms(tmp: Path, keys: int, steps: int) -> dict:
    from mlflow.entities import Metric
    from mlflow.tracking import MlflowClient
    import sqlite3

    uri = f"sqlite:///{tmp}/mlflow.db"
    client = MlflowClient(tracking_uri=uri)
    run = client.create_run(client.create_experiment("bench"))
    points = [Metric(f"m/{k}", float(s), 0, s) for s in range(steps) for k in range(keys)]
    for i in range(0, len(points), 1000):
        client.log_batch(run.info.run_id, metrics=points[i:i + 1000])
    cut = steps - steps // 10  # a kill 10% of the run after its checkpoint
    t0 = time.perf_counter()
    with sqlite3.connect(tmp / "mlflow.db") as db:
        db.execute("DELETE FROM metrics WHERE run_uuid = ? AND step > ?", (run.info.run_id, cut))
        db.execute("DELETE FROM latest_metrics WHERE run_uuid = ?", (run.info.run_id,))
        db.execute("INSERT INTO latest_metrics SELECT key, value, timestamp, step, is_nan, run_uuid FROM metrics m "
                   "WHERE run_uuid = ? AND step = (SELECT MAX(step) FROM metrics WHERE run_uuid = m.run_uuid "
                   "AND key = m.key) GROUP BY key", (run.info.run_id,))
    ms = 1000 * (time.perf_counter() - t0)
    return {"way": "a: drop past-checkpoint points on resume (SQLite only, no MLflow API)", "keys": keys,
            "steps": steps, "deleted_steps": steps - 1 - cut, "delete_ms": round(ms, 1), "per_resume": True}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--keys", type=int, default=20)
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for overrides in ([], ["+experiment=cleaner"]):
            print(json.dumps(checkpoint_write_ms(overrides, Path(tmp), args.repeats)), flush=True)
        print(json.dumps(sqlite_delete_ms(Path(tmp), args.keys, args.steps)), flush=True)


if __name__ == "__main__":
    main()
