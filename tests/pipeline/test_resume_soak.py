"""Soak (slow): kill -9 a training-plus-evaluation run at 20 random moments, some of them with
two resumes started at once, resume each time, then let it finish. The metric history is what
one uninterrupted run would log: every step of every metric once, none missing, the running
episode count never going down, and one Fig. 9 point for every iteration that finished
episodes. Of two resumes at once one owns the run and the other stops in one line. (Resume is
not bit-exact, see components/training/run_state/checkpoint.py, so the final values are not compared
with an uninterrupted run's.)"""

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

from components.training.run_state.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[2]
RUN = "ppo-all-empty5x5-s0"
FRAMES, BATCH = 8192, 1024


def _args(tmp: Path, resume: bool) -> list[str]:
    args = {
        "env.map": "empty5x5", "env.start": "fixed", "train.episodes": "null", "train.eval_policies": "[policy]",
        "env.n_envs": "8", "env.max_steps": "60", "train.frames": str(FRAMES),
        "algo.config.frames_per_batch": str(BATCH), "train.checkpoint_every": "3", "train.eval_every": "2",
        "train.eval_maps": "[empty5x5]", "train.eval_planners": "[zigzag]", "train.eval_episodes": "2",
        "train.progress": "false", "train.target_steps": "null", "tracking.uri": f"sqlite:///{tmp}/mlflow.db",
        "train.checkpoint_dir": str(tmp / "ckpt"), "hydra.run.dir": str(tmp / "run"),
        "train.resume": "true" if resume else "false",
    }
    return [f"{k}={v}" for k, v in args.items()]


def _start(tmp: Path, stderr=subprocess.PIPE) -> subprocess.Popen:
    resume = any((tmp / "ckpt" / RUN).glob("*/last*.pt"))
    return subprocess.Popen([sys.executable, "-m", "pipeline.run", *_args(tmp, resume)], cwd=tmp,
                            stdout=subprocess.DEVNULL, stderr=stderr,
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


def _kill_at(proc: subprocess.Popen, tmp: Path, frames: int, extra_s: float, deadline_s: float = 300,
             rival: subprocess.Popen | None = None) -> bool:
    """Kill ``proc`` ``extra_s`` after a checkpoint of at least ``frames`` exists (machine speed
    does not matter: the moments are tied to the run's progress). True if it was killed."""
    end = time.time() + deadline_s
    while proc.poll() is None and time.time() < end and _frames(tmp) < frames:
        time.sleep(0.05)
    time.sleep(extra_s)
    if rival is not None and rival.poll() is None:  # the rival may own the run: it is killed too
        rival.send_signal(signal.SIGKILL)
        rival.wait()
    if proc.poll() is not None:
        return False
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    return True


def _rivals(tmp: Path) -> tuple[subprocess.Popen, subprocess.Popen]:
    """Two resumes of the run at once (stderr to files: the loser's one line is checked later)."""
    return tuple(_start(tmp, stderr=open(tmp / f"rival-{i}-{time.time_ns()}.err", "w")) for i in range(2))


def check_history(client: MlflowClient, run_id: str, frames: int, batch: int, eval_every: int) -> None:
    """The run's metric history is one uninterrupted run's: see the module docstring."""
    run = client.get_run(run_id)
    history = {k: [(m.step, m.value) for m in client.get_metric_history(run_id, k)] for k in run.data.metrics}
    every = list(range(batch, frames + 1, batch))
    for key, points in history.items():
        steps = [s for s, _ in points]
        assert len(steps) == len(set(steps)), (key, "duplicated steps")
        if key.startswith(("zeroshot/", "summary/")):  # logged once, at the final frame count
            assert steps == [frames], (key, steps)
        elif key in ("greedy/coverage", "greedy/cleaned_all"):  # greedy/steps only when it cleaned
            assert sorted(steps) == every[eval_every - 1::eval_every], (key, sorted(steps))
        elif key in ("perf/frames_per_s", "train/episodes") or key.startswith("losses/"):
            assert sorted(steps) == every, (key, "missing steps", sorted(set(every) - set(steps)))
    episodes = [v for _, v in sorted(history["train/episodes"])]
    assert episodes == sorted(episodes), "train/episodes went down"
    count_at = dict(history["train/episodes"])
    expected = {int(count_at[s]): v for s, v in history.get("train/episode_steps", [])}
    fig9 = dict(history.get("episodes/episode_steps", []))
    assert fig9 == expected, ("Fig. 9 points", sorted(set(expected) ^ set(fig9))[:10])


@pytest.mark.slow
def test_resume_soak__twenty_kills_and_rival_resumes_then_the_run_ends_whole(tmp_path):
    rng = random.Random(12)
    kills = 0
    for attempt in range(20):
        # A moment: after checkpoint k (0 = the one written when the run is made; the last one
        # is written when training stops, so that kill lands in the final evaluation), plus up
        # to 3 s, which also hits checkpoint writes and metric logging.
        moment = (rng.choice(range(0, FRAMES + 1, BATCH)), rng.uniform(0.0, 3.0))
        if attempt % 4 == 3 and _frames(tmp_path) >= 0:
            first, second = _rivals(tmp_path)
            kills += _kill_at(first, tmp_path, *moment, rival=second)
        else:
            kills += _kill_at(_start(tmp_path), tmp_path, *moment)
    final = _start(tmp_path)
    _, err = final.communicate(timeout=600)
    assert final.returncode == 0, err.decode()[-3000:]
    assert kills >= 10  # most attempts really were cut short
    for err in tmp_path.glob("rival-*.err"):  # a rival that lost said so in one line, no traceback
        text = err.read_text()
        assert "Traceback" not in text, text[-2000:]
        assert all("is not free: process" in line for line in text.splitlines() if line.startswith("error:"))

    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    state = load_checkpoint(doc["train"]["checkpoint"])
    assert state["loop"]["frames"] == FRAMES
    assert doc["train"]["frames"] == FRAMES and doc["train"]["run_id"] == state["run_id"]
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    run = client.get_run(state["run_id"])
    assert run.info.status == "FINISHED"
    check_history(client, run.info.run_id, FRAMES, BATCH, eval_every=2)
    # Any other run is one a kill cut before its first checkpoint: it holds no metric.
    experiment = client.get_experiment_by_name("cleaning-robot").experiment_id
    others = [r for r in client.search_runs([experiment]) if r.info.run_id != run.info.run_id]
    assert all(not r.data.metrics for r in others)
