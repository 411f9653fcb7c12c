"""Concurrency through the real command line (slow): two first runs of one run key on a new
SQLite store both work (the schema is made once), get distinct names, and log the shared
baselines once."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from test_reliability_cli import runs, tiny

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_cli__two_first_runs_on_a_new_store_both_work_with_distinct_names(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-m", "pipeline.run",
                               *tiny(tmp_path, **{"hydra.run.dir": str(tmp_path / f"run{i}")})],
                              cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT)}) for i in range(2)]
    errors = [p.communicate(timeout=600)[1] for p in procs]
    for proc, err in zip(procs, errors):
        assert proc.returncode == 0 and "Traceback" not in err, err[-3000:]
    assert sorted(r.info.run_name for r in runs(tmp_path)) == ["ppo-all-empty5x5-s0", "ppo-all-empty5x5-s0-r2"]
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    evaluations = client.get_experiment_by_name("cleaning-robot-evaluate").experiment_id
    rooms = [r for r in client.search_runs([evaluations]) if "mlflow.parentRunId" not in r.data.tags]
    assert [r.info.run_name for r in rooms] == ["baselines-empty5x5-s0"]  # logged once, linked twice
