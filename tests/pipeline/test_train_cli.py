"""``task=train`` end to end through the real command line and Hydra's compose API."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import mlflow
import numpy as np
import torch
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from mlflow.tracking import MlflowClient

from cli_inprocess import run_cli
from components.env.maps.generator import RoomGenerator
from components.training.run_state.checkpoint import load_checkpoint
from pipeline.settings.errors import ConfigError
from pipeline.run import run_task

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "pipeline" / "conf"


def tiny(tmp: Path, **extra: str) -> list[str]:
    args = {
        "env.n_envs": "8", "env.max_steps": "200", "train.frames": "2048", "algo.config.frames_per_batch": "1024",
        "train.eval_maps": "[empty5x5]", "train.eval_planners": "[zigzag]", "train.eval_every": "1",
        "train.progress": "false", "train.target_steps": "null", "tracking.uri": f"sqlite:///{tmp}/mlflow.db",
        "train.checkpoint_dir": str(tmp / "ckpt"), "hydra.run.dir": str(tmp / "run"),
        "eval.max_steps": "100",  # zero-shot episodes of an untrained policy end here, not at the room's cap
    }
    args.update(extra)
    return [f"{k}={v}" for k, v in args.items()]


def cli(args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT)})


def only_run(tmp: Path):
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name("cleaning-robot").experiment_id], "tags.task = 'train'")
    assert len(runs) == 1
    return client, runs[0]


def check_run(tmp: Path, algo: str) -> None:
    client, run = only_run(tmp)
    assert run.info.status == "FINISHED"
    assert run.info.run_name == f"{algo}-all-generated-s0"  # the main job trains on the 5x5 room bank
    assert run.data.tags["algo"] == algo and run.data.tags["variant"] == "all"
    assert run.data.params["algo.name"] == algo and run.data.params["shaping.base"] == "1.5"
    metrics = run.data.metrics
    for key in ("train/episode_steps", "train/return", "train/episodes", "perf/frames_per_s", "greedy/cleaned_all",
                "greedy/coverage", "summary/solved", "zeroshot/coverage", "zeroshot/distance_vs_zigzag"):
        assert key in metrics, key
    assert any(k.startswith("losses/") for k in metrics)
    artefacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"results.json", "config.yaml", "checkpoint", "pictures", "table_i", "learning_curves.png"} <= artefacts
    pictures = {a.path for a in client.list_artifacts(run.info.run_id, "pictures/empty5x5")}
    assert {"pictures/empty5x5/path_policy.png", "pictures/empty5x5/episode_policy.gif"} <= pictures
    doc = json.loads((tmp / "run" / "results.json").read_text())
    assert doc["train"]["frames"] >= 2048 and Path(doc["train"]["checkpoint"]).is_file()
    assert run.info.run_id in doc["train"]["checkpoint"]
    [evaluation] = doc["evaluations"]
    assert evaluation["map"] == "empty5x5" and evaluation["reachable_tiles"] == 25
    assert [p["planner"] for p in evaluation["planners"]] == ["policy", "policy_sample", "zigzag"]


def test_train_cli__ppo_end_to_end_logs_params_metrics_artefacts(tmp_path):
    result = cli(tiny(tmp_path), tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    check_run(tmp_path, "ppo")
    mlflow.set_tracking_uri(f"sqlite:///{tmp_path}/mlflow.db")
    _, run = only_run(tmp_path)
    model = mlflow.pytorch.load_model("models:/cleaning-robot-ppo-all/latest")
    assert model(torch.zeros(3, 19)).shape == (3, 8)  # 8 tile rewards, 8 heading, 3 DNUT (step)


@pytest.mark.parametrize("algo", ["dqn", "dueling_dqn"])
def test_train_compose__dqn_family_end_to_end(tmp_path, algo, monkeypatch):
    monkeypatch.chdir(tmp_path)
    overrides = tiny(tmp_path, **{"algo": algo, "algo.config.warmup_frames": "512",
                                  "algo.config.batch_size": "256"})
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    try:
        run_task(cfg)
    finally:
        mlflow.end_run()
    check_run(tmp_path, algo)


@pytest.mark.parametrize("arg, message", [
    ("variant=foo", "variant: expected one of ['all', 'cleaner', 'no_dnut', 'no_es', 'no_rs', 'original'], got 'foo'"),
    ("shaping.base=-1", "shaping.base: expected a positive number"),
    ("env.n_envs=0", "env.n_envs: expected a positive integer, got 0"),
])
def test_train_cli__config_error_is_one_line_without_traceback(tmp_path, arg, message):
    code, err = run_cli(tiny(tmp_path) + [arg], tmp_path)  # in this process: the real argv and error report
    assert code != 0
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and message in lines[0]


def test_train_cli__resume_after_kill_continues_the_same_run(tmp_path):
    args = tiny(tmp_path, **{"train.frames": "10240", "train.checkpoint_every": "1", "train.eval_every": "0"})
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.run", *args], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None and _checkpoint_frames(tmp_path / "ckpt") < 3072:
        time.sleep(0.3)
    assert proc.poll() is None, "training ended before it could be interrupted"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _, before = only_run(tmp_path)
    steps_before = _steps(tmp_path, before.info.run_id)
    assert 3072 <= steps_before[-1] < 10240
    result = cli(args + ["train.resume=true"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    client, after = only_run(tmp_path)  # the same run, not a second one
    assert after.info.run_id == before.info.run_id and after.info.status == "FINISHED"
    steps = _steps(tmp_path, after.info.run_id)
    assert steps[: len(steps_before)] == steps_before  # nothing logged is lost
    assert steps == list(range(1024, 10240 + 1, 1024))  # the count goes on, nothing twice


def _checkpoint_frames(folder: Path) -> int:
    found = list(folder.glob("ppo-all-generated-s0/*/last.pt"))  # <run key>/<run id>/last.pt
    if not found:
        return 0
    path = found[0]
    try:
        return int(load_checkpoint(path)["loop"]["frames"])
    except (ValueError, OSError, RuntimeError):
        return 0


def _steps(tmp: Path, run_id: str) -> list[int]:
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")
    return sorted(m.step for m in client.get_metric_history(run_id, "perf/frames_per_s"))


def test_train_compose__generated_rooms_draw_a_room_per_reset(tmp_path, monkeypatch):
    from pipeline.build import make_env
    from pipeline.settings.load import load_settings

    overrides = tiny(tmp_path, **{"env.map": "generated", "env.generator_bank": "6",  # rooms of several sizes
                                  "env.generator.height": "[5,12]", "env.generator.width": "[5,12]"})
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = load_settings(compose("config", overrides=overrides))
    maps = cfg.maps
    assert len(maps) == 6 and len({m.shape for m in maps}) > 1
    assert all(m.reachable_tiles == m.free_tiles for m in maps)  # generated rooms are connected
    env = make_env(cfg, maps, seed=0)
    seen = set()
    td = env.reset()
    for _ in range(40):
        seen.update(td["map_id"].tolist())
        td["_reset"] = torch.ones(8, 1, dtype=torch.bool)
        td = env.reset(td)
    assert seen == set(range(6))


def test_train_compose__init_from_starts_from_another_runs_weights(tmp_path, monkeypatch):
    from pipeline.train import train

    monkeypatch.chdir(tmp_path)
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        first = compose("config", overrides=tiny(tmp_path))
        result = train(first)
        result["tracker"].finish()
        source = result["summary"]["checkpoint"]
        weights = load_checkpoint(source)["trainer"]["actor"]
        second = compose("config", overrides=tiny(tmp_path, **{
            "env.map": "kitchen12x8", "train.init_from": source, "train.frames": "1024"}))
    from pipeline.build import make_env, make_trainer
    from pipeline.settings.load import load_settings
    from pipeline.train.session import init_weights

    second, other = load_settings(second), None
    trainer = make_trainer(second, make_env(second, second.maps))
    init_weights(second, trainer)
    for key, value in trainer.actor.state_dict().items():
        assert torch.equal(value, weights[key]), key
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        other = load_settings(compose("config", overrides=tiny(tmp_path, **{"algo": "dqn",
                                                                             "train.init_from": source})))
    dqn = make_trainer(other, make_env(other, other.maps))
    with pytest.raises(ConfigError, match="expected a 'dqn' checkpoint, got 'ppo'"):
        init_weights(other, dqn)


@pytest.mark.parametrize("experiment", [None, *sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))])
def test_training_maps__generated_rooms_never_use_a_suite_seed(tmp_path, experiment):
    from components.env.maps.suites import SUITES, training_room_seeds
    from pipeline.settings.load import load_settings

    overrides = ["env.map=generated"] if experiment is None else [f"+experiment={experiment}"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides)
    if cfg.env.map != "generated":
        pytest.skip(f"+experiment={experiment} trains on {cfg.env.map}, not on generated rooms")
    seeds = training_room_seeds(cfg.seed, cfg.env.generator_bank)
    assert all(set(seeds).isdisjoint(suite.seeds) for suite in SUITES.values())
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        small = compose("config", overrides=[*overrides, "env.generator_bank=4", "seed=7"])
    maps = load_settings(small).maps
    generator = RoomGenerator(**{k: v for k, v in small.env.generator.items() if k != "_target_"})
    assert maps[3] == generator(np.random.default_rng(7 * 100_000 + 3))  # room i from its own seed


@pytest.mark.parametrize("overrides,message", [
    (["env.map=generated", "seed=10000"], "would reach the evaluation suites' room seeds"),
    (["env.map=suite:smoke"], "'suite:smoke' is an evaluation suite"),
])
def test_training_maps__settings_that_touch_the_suites_are_refused(overrides, message):
    from pipeline.settings.load import load_settings

    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides)
    with pytest.raises(ConfigError, match=message):
        load_settings(cfg)
