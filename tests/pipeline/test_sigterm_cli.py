"""SIGTERM (what ``timeout``, ``docker stop`` and job schedulers send) through the real command
line: one ``interrupted:`` line, exit status 143, no traceback, every run in its true state;
and a study stopped so, then run again at once, counts the stopped trial as failed, not running."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from mlflow.tracking import MlflowClient

from test_reliability_cli import RUN, runs, tiny

ROOT = Path(__file__).resolve().parents[2]
LINE = "interrupted: stopped by SIGTERM; a training run is marked KILLED (train.resume=true continues it)"


def start(args: list[str], cwd: Path, log: Path) -> subprocess.Popen:
    with log.open("w") as err:  # a file, not a pipe: a chatty child never blocks on a full pipe
        return subprocess.Popen([sys.executable, "-m", "pipeline.run", *args], cwd=cwd, stdout=subprocess.DEVNULL,
                                stderr=err, env={**os.environ, "PYTHONPATH": str(ROOT)})


def wait_for(folder: Path, pattern: str, proc: subprocess.Popen, deadline_s: float = 300) -> None:
    end = time.time() + deadline_s
    while proc.poll() is None and time.time() < end and not any(folder.glob(pattern)):
        time.sleep(0.1)
    assert proc.poll() is None and any(folder.glob(pattern)), "the child ended or never checkpointed"


def terminate(proc: subprocess.Popen, log: Path) -> str:
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return log.read_text()


def assert_one_interrupted_line(proc: subprocess.Popen, err: str) -> None:
    assert proc.returncode == 143, err[-3000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-3000:]
    assert [line for line in err.splitlines() if line.startswith(("interrupted:", "error:"))] == [LINE]


@pytest.mark.slow  # a fresh interpreter and a training, then its resume: about a minute on a busy 2-core machine
def test_cli__sigterm_during_training_ends_the_run_killed_and_resume_finishes_it(tmp_path):
    args = tiny(tmp_path, **{"train.frames": "100000000", "train.max_seconds": "null"})
    proc = start(args, tmp_path, tmp_path / "err.log")
    wait_for(tmp_path / "ckpt", "*/*/last.pt", proc)
    time.sleep(1.0)  # inside the training loop
    assert_one_interrupted_line(proc, terminate(proc, tmp_path / "err.log"))
    [run] = runs(tmp_path)
    assert run.info.status == "KILLED" and run.data.tags["error"] == "interrupted (SIGTERM)"

    # Nothing lost: the checkpoint resumes the same run (train.max_seconds only says when to stop).
    proc = start(args + ["train.resume=true", "train.max_seconds=3"], tmp_path, tmp_path / "resume.log")
    assert proc.wait(timeout=600) == 0, (tmp_path / "resume.log").read_text()[-3000:]
    [again] = runs(tmp_path)
    assert again.info.run_id == run.info.run_id and again.info.status == "FINISHED" and again.info.run_name == RUN


def _study_args(tmp: Path) -> list[str]:
    return ["study=shaping", "study.n_trials=1", "study.seeds=[0]", "study.zero_shot_map=null", "env.n_envs=8",
            "env.max_steps=200", "train.frames=16384", "algo.config.frames_per_batch=1024", "train.eval_every=4",
            "train.progress=false", f"train.checkpoint_dir={tmp / 'ckpt'}", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"study.storage=sqlite:///{tmp}/optuna.db", f"hydra.run.dir={tmp / 'run'}", "tracking.system_metrics=false"]


def _study_runs(tmp: Path) -> dict[str, list]:
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")
    found = client.search_runs([client.get_experiment_by_name("cleaning-robot-shaping").experiment_id])
    return {role: [r for r in found if r.data.tags.get("study_role") == role] for role in ("parent", "train")}


@pytest.mark.slow  # two study commands with a training each: about two minutes on a busy 2-core machine
def test_cli__sigterm_during_a_study_then_a_rerun_leaves_no_trial_running(tmp_path):
    proc = start(_study_args(tmp_path), tmp_path, tmp_path / "err.log")
    wait_for(tmp_path / "ckpt", "*/*/last.pt", proc)
    assert_one_interrupted_line(proc, terminate(proc, tmp_path / "err.log"))
    study = optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db")
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.FAIL]  # not RUNNING: no heartbeat to wait for
    stopped = _study_runs(tmp_path)
    assert [r.info.status for r in stopped["parent"]] == ["KILLED"]
    assert [(r.info.status, r.data.tags["error"]) for r in stopped["train"]] == [("KILLED", "interrupted (SIGTERM)")]

    # Run again at once: the stopped trial stays failed, one new trial completes, the parent ends in its true state.
    again = subprocess.run([sys.executable, "-m", "pipeline.run", *_study_args(tmp_path)], cwd=tmp_path,
                           capture_output=True, text=True, timeout=900, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert again.returncode == 0 and "Traceback" not in again.stderr, again.stderr[-3000:]
    summary = next(line for line in again.stdout.splitlines() if line.startswith("study shaping:"))
    assert "1 complete" in summary and "1 failed" in summary and "0 running" in summary, summary
    study = optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db")
    assert sorted(t.state.name for t in study.trials) == ["COMPLETE", "FAIL"]
    after = _study_runs(tmp_path)
    assert [r.info.status for r in after["parent"]] == ["FINISHED"]
    assert sorted(r.info.status for r in after["train"]) == ["FINISHED", "KILLED"]
