"""Soak (slow): kill -9 a training-plus-evaluation run at 10 random moments, resume each time,
then let it finish. No MLflow metric step is missing or duplicated and the frame count is the
budget's. (Resume is not bit-exact, see components/training/checkpoint.py, so the final
metrics are not compared with an uninterrupted run's.)"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from components.training.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[2]
RUN = "ppo-all-empty5x5-s0"
FRAMES, BATCH = 8192, 1024


def _args(tmp: Path, resume: bool) -> list[str]:
    args = {
        "env.n_envs": "8", "env.max_steps": "60", "train.frames": str(FRAMES),
        "algo.config.frames_per_batch": str(BATCH), "train.checkpoint_every": "1", "train.eval_every": "2",
        "train.eval_maps": "[empty5x5]", "train.eval_planners": "[zigzag]", "train.eval_episodes": "2",
        "train.progress": "false", "train.target_steps": "null", "tracking.uri": f"sqlite:///{tmp}/mlflow.db",
        "train.checkpoint_dir": str(tmp / "ckpt"), "hydra.run.dir": str(tmp / "run"),
        "train.resume": "true" if resume else "false",
    }
    return [f"{k}={v}" for k, v in args.items()]


def _start(tmp: Path) -> subprocess.Popen:
    resume = any((tmp / "ckpt" / RUN).glob("*/last*.pt"))
    return subprocess.Popen([sys.executable, "-m", "pipeline.run", *_args(tmp, resume)], cwd=tmp,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})


def _frames(tmp: Path) -> int:
    """Frames of the newest readable checkpoint (-1: none yet)."""
    best = -1
    for path in (tmp / "ckpt" / RUN).glob("*/last.pt"):
        try:
            best = max(best, int(load_checkpoint(path)["loop"]["frames"]))
        except (ValueError, KeyError, FileNotFoundError):
            continue
    return best


def _kill_at(proc: subprocess.Popen, tmp: Path, frames: int, extra_s: float, deadline_s: float = 300) -> bool:
    """Kill ``proc`` ``extra_s`` after a checkpoint of at least ``frames`` exists (machine speed
    does not matter: the moments are tied to the run's progress). True if it was killed."""
    end = time.time() + deadline_s
    while proc.poll() is None and time.time() < end and _frames(tmp) < frames:
        time.sleep(0.05)
    time.sleep(extra_s)
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


@pytest.mark.slow
def test_resume_soak__ten_kills_then_the_run_ends_whole(tmp_path):
    rng = random.Random(12)
    kills = 0
    for _ in range(10):
        # A moment: after checkpoint k (0 = the one written when the run is made; the last one
        # is written when training stops, so that kill lands in the final evaluation), plus up
        # to 3 s, which also hits checkpoint writes and metric logging.
        kills += _kill_at(_start(tmp_path), tmp_path, rng.choice(range(0, FRAMES + 1, BATCH)),
                          rng.uniform(0.0, 3.0))
    final = _start(tmp_path)
    _, err = final.communicate(timeout=600)
    assert final.returncode == 0, err.decode()[-3000:]
    assert kills >= 5  # most attempts really were cut short

    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    state = load_checkpoint(doc["train"]["checkpoint"])
    assert state["loop"]["frames"] == FRAMES
    assert doc["train"]["frames"] == FRAMES and doc["train"]["run_id"] == state["run_id"]
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    run = client.get_run(state["run_id"])
    assert run.info.status == "FINISHED"
    steps = [m.step for m in client.get_metric_history(run.info.run_id, "perf/frames_per_s")]
    assert steps == list(range(BATCH, FRAMES + 1, BATCH))
    for key in run.data.metrics:
        history = [m.step for m in client.get_metric_history(run.info.run_id, key)]
        assert len(history) == len(set(history)), (key, history)
        if key.startswith("zeroshot/"):  # the final evaluation, logged once at the final frame count
            assert history == [FRAMES], (key, history)
    # Any other run is one a kill cut before its first checkpoint: it holds no metric.
    experiment = client.get_experiment_by_name("cleaning-robot").experiment_id
    others = [r for r in client.search_runs([experiment]) if r.info.run_id != run.info.run_id]
    assert all(not r.data.metrics for r in others)
