"""``task=study``: a real Optuna study on SQLite whose trials are tracked MLflow runs."""

from __future__ import annotations

from pathlib import Path

import mlflow
import optuna
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from pipeline.run import run_task
from pipeline.study import trial_score

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def test_study__trials_are_stored_and_tracked_and_can_be_continued(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    overrides = ["task=study", "study.n_trials=2", f"study.storage=sqlite:///{tmp_path}/optuna.db",
                 "env.n_envs=8", "env.max_steps=60", "train.frames=1024", "algo.config.frames_per_batch=512",
                 "train.eval_every=1", "train.progress=false", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db",
                 f"train.checkpoint_dir={tmp_path}/ckpt"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides)
    try:
        best = run_task(cfg)
        best = run_task(cfg)  # the stored study is continued, not restarted
    finally:
        mlflow.end_run()
    study = optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db")
    assert len(study.trials) == 4 and best["trials"] == 4
    assert all(1.0 <= t.params["shaping.base"] <= 3.0 for t in study.trials)
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("cleaning-robot-shaping").experiment_id])
    assert sorted(int(r.data.tags["trial"]) for r in runs) == [0, 1, 2, 3]
    assert sorted(r.info.run_name for r in runs)[0] == "ppo-all-empty5x5-s0-shaping-t0"
    assert {t.user_attrs["run_id"] for t in study.trials} == {r.info.run_id for r in runs}


def test_study__unsolved_trials_rank_after_every_solved_one():
    assert trial_score({"solved_at_frames": None, "metrics": {}}, "frames_to_solve", 1000) == 1001
    assert trial_score({"solved_at_frames": 512, "metrics": {}}, "frames_to_solve", 1000) == 512
