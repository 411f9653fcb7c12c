"""A tracking server killed during a training, through the real command line and a real
``mlflow server``: the trainer ends within a bounded time with one error line that says the run
shows RUNNING there and how to continue it; once the server is back, ``train.resume=true``
finishes the same run with no metric step twice or missing."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from benchmarks.reliability.mlflow_server import free_port, kill_server, start_server
from test_reliability_cli import RUN, tiny

ROOT = Path(__file__).resolve().parents[2]
#: The command line's bound (pipeline/runs/outage.py): 3 retries 2, 4 and 8 s apart for a dead server.
WITHIN_S = 60


def _train(args: list[str], cwd: Path, log: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MLFLOW_HTTP_REQUEST")}  # the defaults
    with log.open("w") as err:
        return subprocess.Popen([sys.executable, "-m", "pipeline.run", *args], cwd=cwd, stdout=subprocess.DEVNULL,
                                stderr=err, env={**env, "PYTHONPATH": str(ROOT)})


@pytest.mark.slow  # two server starts (a minute each on a busy 2-core machine) and two trainings
def test_cli__a_killed_tracking_server_ends_the_training_in_one_line_and_resume_finishes_it(tmp_path):
    port, store = free_port(), tmp_path / "server"
    url = f"http://127.0.0.1:{port}"
    args = tiny(tmp_path, **{"tracking.uri": url, "train.frames": "100000000", "train.max_seconds": "null"})
    server = start_server(store, port)
    trainer = _train(args, tmp_path, tmp_path / "err.log")
    try:
        end = time.time() + 300
        while trainer.poll() is None and time.time() < end and not list((tmp_path / "ckpt").glob("*/*/last.pt")):
            time.sleep(0.2)
        time.sleep(3.0)  # a metric flush or two reached the server
        kill_server(server)
        killed = time.monotonic()
        trainer.wait(timeout=300)
        took = time.monotonic() - killed
    finally:
        if trainer.poll() is None:
            trainer.kill()
            trainer.wait()
        kill_server(server)
    err = (tmp_path / "err.log").read_text()
    assert trainer.returncode == 1 and "Traceback" not in err, err[-3000:]
    assert took < WITHIN_S, took
    [line] = [ln for ln in err.splitlines() if ln.startswith(("error:", "interrupted:"))]
    assert line.startswith(f"error: tracking.uri: the server {url} stopped answering (connection refused, after 3 "
                           "retries; MLFLOW_HTTP_REQUEST_MAX_RETRIES and MLFLOW_HTTP_REQUEST_TIMEOUT"), line
    assert f"the run {RUN} (" in line and "shows RUNNING" in line and "train.resume=true continues it" in line
    [ckpt] = (tmp_path / "ckpt").glob("*/*/last.pt")

    server = start_server(store, port)  # the same store, back
    try:
        client = MlflowClient(tracking_uri=url)
        [run] = client.search_runs([client.get_experiment_by_name("cleaning-robot").experiment_id])
        assert run.info.status == "RUNNING" and run.info.run_id == ckpt.parent.name  # what the line said
        resume = _train(args + ["train.resume=true", "train.max_seconds=3"], tmp_path, tmp_path / "resume.log")
        assert resume.wait(timeout=600) == 0, (tmp_path / "resume.log").read_text()[-3000:]
        run = client.get_run(run.info.run_id)
        steps = [m.step for m in client.get_metric_history(run.info.run_id, "perf/frames_per_s")]
    finally:
        kill_server(server)
    assert run.info.status == "FINISHED"
    assert sorted(steps) == list(range(1024, max(steps) + 1, 1024))  # each step once, none missing
