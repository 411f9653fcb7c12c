"""``train.collector`` / ``train.workers`` / ``ray.*`` through the config layer and the command line."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from components.training.run_state.checkpoint import load_checkpoint
from pipeline.settings.errors import ConfigError
from pipeline.settings.load import load_settings

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "pipeline" / "conf"


def _settings(*overrides: str):
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return load_settings(compose("config", overrides=list(overrides)))


def test_settings__collector_defaults_to_single_and_types_the_parallel_keys():
    t = _settings().train
    assert (t.collector, t.ray_address, t.ray_sync) == ("single", None, False)
    t = _settings("train.collector=ray", "train.workers=4", "ray.address=auto", "ray.sync=true").train
    assert (t.collector, t.workers, t.ray_address, t.ray_sync, t.ray_cpus) == ("ray", 4, "auto", True, 1.0)


@pytest.mark.parametrize("overrides, message", [
    (["train.collector=threads"], "train.collector: expected one of ['single', 'sync', 'async', 'ray'], got 'threads'"),
    (["train.collector=async", "train.workers=0"], "train.workers: expected a positive integer, got 0"),
    (["train.collector=sync", "train.workers=3"], "train.workers: expected a divisor of env.n_envs (512"),
    (["train.collector=async", "algo=dqn"], "train.collector=async: expected algo=ppo"),
    (["train.collector=ray", "ray.address=''"], "ray.address: expected null (start a local Ray) or a cluster"),
    (["train.collector=ray", "ray.sync=maybe"], "ray.sync: expected true or false"),
    (["train.collector=sync", "algo.config.frames_per_batch=8448"],
     "algo.config.frames_per_batch: expected a multiple of env.n_envs (512)"),
])
def test_settings__bad_parallel_keys_stop_in_one_line(overrides, message):
    with pytest.raises(ConfigError) as err:
        _settings(*overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def _tiny(tmp: Path, *extra: str) -> list[str]:
    return ["env.n_envs=16", "env.max_steps=60", "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512",
            "train.frames=40960", "train.episodes=null", "train.eval_every=0", "train.eval_maps=[empty5x5]",
            "train.eval_planners=[zigzag]", "train.eval_policies=[policy]", "train.eval_episodes=1",
            "train.progress=false", "train.checkpoint_every=1", "train.collector=async", "train.workers=2",
            "tracking.system_metrics=false", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"train.checkpoint_dir={tmp}/ckpt", f"hydra.run.dir={tmp}/run", *extra]


def _workers(proc: subprocess.Popen) -> list[psutil.Process]:
    return [p for p in psutil.Process(proc.pid).children(recursive=True) if "spawn" in " ".join(p.cmdline())]


def _trained_frames(tmp: Path) -> int:
    found = list(tmp.glob("ckpt/*/*/last.pt"))
    try:
        return load_checkpoint(str(found[0]))["loop"]["frames"] if found else 0
    except (OSError, ValueError, EOFError, RuntimeError):  # caught mid-write
        return 0


@pytest.mark.slow
def test_cli__a_killed_worker_ends_the_run_in_one_line_and_it_resumes(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "pipeline.run", *_tiny(tmp_path)]
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not _trained_frames(tmp_path):  # the workers run and batches were learned: mid-run
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else "timeout"
        time.sleep(0.5)
    _workers(proc)[-1].send_signal(signal.SIGKILL)
    _, stderr = proc.communicate(timeout=120)
    lines = [line for line in stderr.splitlines() if line.startswith("error:")]
    assert proc.returncode == 1 and len(lines) == 1, stderr[-2000:]
    assert "CollectorFailed: a collector worker failed" in lines[0] and "checkpoint resumes it" in lines[0]
    [ckpt] = tmp_path.glob("ckpt/*/*/last.pt")
    frames_at_kill = load_checkpoint(str(ckpt))["loop"]["frames"]
    assert 0 < frames_at_kill < 40960
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    [run] = client.search_runs([client.get_experiment_by_name("cleaning-robot").experiment_id], "tags.task = 'train'")
    assert run.info.status == "FAILED" and "CollectorFailed" in run.data.tags["error"]

    again = subprocess.run([*cmd, "train.resume=true"], cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=400)
    assert again.returncode == 0, again.stderr[-3000:]
    run = client.get_run(run.info.run_id)
    assert run.info.status == "FINISHED" and load_checkpoint(str(ckpt))["loop"]["frames"] >= 40960
