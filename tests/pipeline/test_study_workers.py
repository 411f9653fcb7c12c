"""Two worker processes on one PostgreSQL study, tracked by a real ``mlflow server`` over HTTP.

PostgreSQL: ``TEST_POSTGRES_URL`` (``.ci/run`` starts one with ``.ci/start-postgres``), else
the same script when a PostgreSQL server is installed here, else the test is skipped.
"""

from __future__ import annotations

import os
import subprocess
import sys
import uuid
from pathlib import Path

import optuna
import pytest
from mlflow.tracking import MlflowClient

from benchmarks.reliability.mlflow_server import free_port, kill_server, start_server

ROOT = Path(__file__).resolve().parents[2]


def _postgres_url() -> str:
    url = os.environ.get("TEST_POSTGRES_URL")
    if url:
        return url
    if not list(Path("/usr/lib/postgresql").glob("*/bin/initdb")):
        pytest.skip("no PostgreSQL here: .ci/run installs and starts one (.ci/start-postgres)")
    return subprocess.run([str(ROOT / ".ci" / "start-postgres")], capture_output=True, text=True, check=True,
                          timeout=120).stdout.strip()


@pytest.fixture
def postgres_db():
    """A fresh database on the test PostgreSQL; its URL."""
    import psycopg

    url = _postgres_url()
    name = f"study_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(url, autocommit=True) as conn:
        conn.execute(f"CREATE DATABASE {name}")
    yield url.rsplit("/", 1)[0] + f"/{name}"
    with psycopg.connect(url, autocommit=True) as conn:
        conn.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


@pytest.fixture
def mlflow_server(tmp_path):
    """A real ``mlflow server`` on localhost (SQLite backend, artefacts served by it); its URL.

    Killed as a whole process group at the end: its uvicorn and job runner outlive its first process.
    """
    port = free_port()
    try:
        proc = start_server(tmp_path / "server", port)
    except RuntimeError as err:
        pytest.fail(str(err))
    yield f"http://127.0.0.1:{port}"
    kill_server(proc)


def test_study_workers__two_workers_share_one_postgres_study_every_trial_once(tmp_path, postgres_db, mlflow_server,
                                                                              study_overrides):
    args = ["study=shaping", "study.n_trials=2", "study.seeds=[0]", "study.zero_shot_map=null"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    workers = []
    for k in range(2):
        folder = tmp_path / f"worker{k}"
        folder.mkdir()
        cmd = [sys.executable, "-m", "pipeline.run", *args,
               *study_overrides(folder, **{"study.storage": postgres_db, "tracking.uri": mlflow_server})]
        workers.append(subprocess.Popen(cmd, cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True))
    for w in workers:
        out, err = w.communicate(timeout=500)
        assert w.returncode == 0, err[-3000:]
    study = optuna.load_study(study_name="shaping", storage=postgres_db)
    assert sorted(t.number for t in study.trials) == [0, 1, 2, 3]
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    client = MlflowClient(tracking_uri=mlflow_server)
    experiment = client.get_experiment_by_name("cleaning-robot-shaping")
    runs = client.search_runs([experiment.experiment_id], max_results=100)
    parents = [r for r in runs if r.data.tags.get("study_role") == "parent"]
    trials = [r for r in runs if r.data.tags.get("study_role") == "train"]  # one seed: a training run a trial
    assert len(parents) == 1
    assert sorted(int(r.data.tags["trial"]) for r in trials) == [0, 1, 2, 3]  # each trial ran exactly once
    assert {r.data.tags["mlflow.parentRunId"] for r in trials} == {parents[0].info.run_id}
    assert {t.user_attrs["run_id"] for t in study.trials} == {r.info.run_id for r in trials}
    assert all("study/objective" in r.data.metrics for r in trials)
    artefacts = {a.path for a in client.list_artifacts(parents[0].info.run_id)}
    assert {"optuna", "trials.csv"} <= artefacts  # logged through the server's artefact proxy
