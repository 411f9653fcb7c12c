"""Every run ends in its true state, through the real command line and the real MLflow store:
a failure after the run exists ends it FAILED with the reason as a tag, Ctrl-C ends it KILLED
with one line and exit status 130, and a study refused at once leaves no run and no study."""

from __future__ import annotations

import gc
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from mlflow.tracking import MlflowClient

from cli_inprocess import assert_one_line_error, error_lines, run_cli
from test_reliability_cli import runs, tiny

ROOT = Path(__file__).resolve().parents[2]


def _tmpfs(folder: Path, size: str):
    folder.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here (needs root)")
    yield folder
    gc.collect()  # files the failed run left open (its frames) are closed first
    if subprocess.run(["umount", str(folder)], capture_output=True).returncode != 0:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


@pytest.fixture
def small_disk(tmp_path):
    """A 64 KiB tmpfs (a full disk after the first few writes); skipped where mounting is not allowed."""
    yield from _tmpfs(tmp_path / "small", "64k")


@pytest.fixture
def store_disk(tmp_path):
    """A 16 MiB tmpfs for a store that is then made read-only."""
    yield from _tmpfs(tmp_path / "store", "16m")


def test_cli__a_full_disk_after_the_run_exists_ends_it_failed_with_the_reason(tmp_path, small_disk):
    code, err = run_cli(tiny(tmp_path, **{"train.checkpoint_dir": str(small_disk / "ckpt")}), tmp_path)
    assert "Traceback" not in err, err[-2000:]
    [line] = error_lines(err)
    assert code == 1 and "No space left on device" in line, (code, err[-2000:])
    [run] = runs(tmp_path)
    assert run.info.status == "FAILED"
    assert "No space left on device" in run.data.tags["error"] and "\n" not in run.data.tags["error"]


def _first_checkpoint(folder: Path, proc: subprocess.Popen, deadline_s: float = 120) -> None:
    end = time.time() + deadline_s
    while proc.poll() is None and time.time() < end and not any(folder.glob("*/*/last.pt")):
        time.sleep(0.1)


@pytest.mark.slow  # a fresh interpreter and a training: about 40 s on a busy 2-core machine
def test_cli__sigint_ends_the_run_killed_in_one_line_with_exit_130(tmp_path):
    args = tiny(tmp_path, **{"train.frames": "100000000", "train.max_seconds": "null"})
    # A shell's background jobs ignore SIGINT, and Python keeps an ignored SIGINT ignored: as a
    # terminal's foreground process would, the child starts with the default disposition.
    proc = subprocess.Popen([sys.executable, "-m", "pipeline.run", *args], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(ROOT)},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _first_checkpoint(tmp_path / "ckpt", proc)
        time.sleep(1.0)  # inside the training loop
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err[-2000:]
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err[-2000:]
    assert [line for line in err.splitlines() if line.startswith("interrupted:")] == [
        "interrupted: stopped by SIGINT; a training run is marked KILLED (train.resume=true continues it)"]
    [run] = runs(tmp_path)
    assert run.info.status == "KILLED" and run.data.tags["error"] == "interrupted (SIGINT)"


def test_cli__a_study_with_no_trials_leaves_no_run_and_no_study(tmp_path):
    storage = f"sqlite:///{tmp_path}/optuna.db"
    args = ["study=shaping", "study.n_trials=0", f"study.storage={storage}",
            f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"hydra.run.dir={tmp_path / 'run'}"]
    code, err = run_cli(args, tmp_path)
    assert_one_line_error(code, err, "study.n_trials: expected a positive integer or null")
    if (tmp_path / "mlflow.db").exists():
        client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
        assert client.search_runs([e.experiment_id for e in client.search_experiments()]) == []
    if (tmp_path / "optuna.db").exists():
        assert optuna.get_all_study_summaries(storage) == []


def _versions(tmp: Path, run_id: str) -> list:
    return MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db").search_model_versions(f"run_id='{run_id}'")


def test_cli__a_run_that_learned_nothing_says_so_and_is_not_registered(tmp_path):
    # 2 x 128 steps a row in a 20x20 room, episodes of up to 500 steps: no training episode ends.
    code, err = run_cli(tiny(tmp_path, **{"env.max_steps": "500", "env.map": "living20",
                                                   "train.eval_every": "0"}), tmp_path)
    assert code == 0, err[-2000:]
    warnings = [line for line in err.splitlines() if line.startswith("warning: run ")]
    assert len(warnings) == 1 and "learned nothing: 0 training episodes finished" in warnings[0], err[-2000:]
    assert "not registered as a model (tracking.register_untrained=true registers it)" in warnings[0]
    [run] = runs(tmp_path)
    assert run.info.status == "FINISHED" and "0 training episodes finished" in run.data.tags["learned_nothing"]
    assert "model_name" not in run.data.tags and _versions(tmp_path, run.info.run_id) == []


def test_cli__no_training_at_all_is_registered_only_when_asked(tmp_path):
    args = tiny(tmp_path, **{"train.max_seconds": "0", "tracking.register_untrained": "true"})
    code, err = run_cli(args, tmp_path)
    assert code == 0, err[-2000:]
    [warning] = [line for line in err.splitlines() if line.startswith("warning: run ")]
    assert "the weights are unchanged from the start" in warning and "registered anyway" in warning
    [run] = runs(tmp_path)
    assert "the weights are unchanged" in run.data.tags["learned_nothing"]
    assert len(_versions(tmp_path, run.info.run_id)) == 1


def test_cli__a_read_only_store_is_refused_at_once(tmp_path, store_disk):
    assert run_cli(["task=evaluate", "env.map=empty5x5", "env.start=fixed", "eval.planners=[zigzag]", "eval.pictures=false",
                    f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"hydra.run.dir={tmp_path / 'a'}"], tmp_path)[0] == 0
    shutil.copy(tmp_path / "mlflow.db", store_disk / "mlflow.db")  # a store nothing has open, then read-only
    subprocess.run(["mount", "-o", "remount,ro", str(store_disk)], check=True)
    store = f"sqlite:///{store_disk}/mlflow.db"
    start = time.monotonic()
    code, err = run_cli(tiny(tmp_path, **{"tracking.uri": store}), tmp_path)
    assert_one_line_error(code, err, "cannot be written: Read-only file system")
    assert time.monotonic() - start < 30 and not (tmp_path / "ckpt").exists()


def test_cli__a_server_that_does_not_answer_is_reported_within_30_s(tmp_path):
    import socket

    with socket.socket() as silent:  # accepts connections (the kernel's backlog) and never answers
        silent.bind(("127.0.0.1", 0))
        silent.listen(8)
        start = time.monotonic()
        code, err = run_cli(tiny(tmp_path, **{"tracking.uri": f"http://127.0.0.1:{silent.getsockname()[1]}"}),
                            tmp_path)
    assert_one_line_error(code, err, "no answer from the server within 10 s")
    assert time.monotonic() - start < 30


def test_save_checkpoint__a_full_disk_is_an_oserror_wherever_the_write_stops(small_disk):
    import torch

    from components.training.run_state.checkpoint import save_checkpoint

    stopped = 0
    for n in range(8_000, 24_000, 500):  # 32-96 kB of weights against 64 KiB of disk
        try:
            save_checkpoint(small_disk / "last.pt", {"w": torch.zeros(n)})
        except OSError:  # never torch's RuntimeError from closing the half-written archive
            stopped += 1
        for f in small_disk.iterdir():
            f.unlink()
    assert stopped > 0
