"""The learned cleaner's recipe (+experiment=cleaner) through the real command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from components.training.run_state.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[2]


def cli(args: list[str], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT)})


def tiny_recipe(tmp: Path) -> list[str]:
    return ["+experiment=cleaner", "env.n_envs=8", "env.max_steps=300", "env.generator_bank=4",
            "env.generator.height=[6,8]", "env.generator.width=[6,8]", "train.frames=2048",
            "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512", "train.warm_start.rooms=2",
            "train.warm_start.epochs=2", "train.eval_maps=[kitchen12x8]", "train.eval_planners=[zigzag]",
            "train.progress=false", f"tracking.uri=sqlite:///{tmp}/mlflow.db", f"train.checkpoint_dir={tmp}/ckpt",
            f"hydra.run.dir={tmp}/run",
            "eval.max_steps=300"]  # the untrained policy plays kitchen12x8 to the cap: seconds a thousand steps


def test_cleaner_recipe__tiny_run_warm_starts_trains_and_evaluates(tmp_path):
    proc = cli(tiny_recipe(tmp_path), tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert doc["train"]["frames"] >= 2048
    state = load_checkpoint(doc["train"]["checkpoint"])
    assert state["policy_spec"]["kind"] == "move_scorer" and state["variant"]["name"] == "cleaner"
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    run = client.get_run(doc["train"]["run_id"])
    assert 0.0 <= run.data.metrics["warm_start/accuracy"] <= 1.0
    assert run.data.metrics["warm_start/steps"] > 0


def test_warm_start__teacher_settings_change_the_teacher_only():
    from hydra import compose, initialize_config_dir

    from pipeline.settings.load import load_settings

    with initialize_config_dir(config_dir=str(ROOT / "pipeline" / "conf"), version_base=None):
        cfg = compose("config", overrides=["+experiment=cleaner", "++train.warm_start.planner_settings.row_bias=777",
                                           "env.generator_bank=2"])
    settings = load_settings(cfg)
    ws = settings.train.warm_start
    teacher = settings.planners.with_settings(ws.planner, ws.planner_settings)
    assert teacher.build(["tour"])["tour"].settings.row_bias == 777
    assert settings.planners.build(["tour"])["tour"].settings.row_bias == cfg.planners.tour.row_bias != 777


def test_cleaner_rl__dagger_then_an_anchored_actor_through_the_cli(tmp_path):
    args = [a if a != "+experiment=cleaner" else "+experiment=cleaner_rl" for a in tiny_recipe(tmp_path)]
    args = [a for a in args if not a.startswith("train.frames=")] + [
        "train.frames=4096", "algo.config.critic_warmup=1024", "+train.warm_start.dagger_rounds=1",
        "+train.warm_start.dagger_epochs=1", "+train.warm_start.planner_settings.recover=order"]
    proc = cli(args, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    state = load_checkpoint(doc["train"]["checkpoint"])
    anchor, actor = state["trainer"]["anchor"], state["trainer"]["actor"]
    assert any(not (anchor[k] == actor[f"module.0.module.{k}"]).all() for k in anchor)  # the actor moved off it
    assert state["config"]["variant"]["transforms"][6]["weight"] == 3.0  # TimeCost is on
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    run = client.get_run(doc["train"]["run_id"])
    assert run.data.metrics["warm_start/dagger_rounds"] == 1.0
    assert run.data.metrics["losses/anchor"] >= 0.0
