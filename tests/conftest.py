"""Shared test helpers: hand-drawn maps."""

from __future__ import annotations

import os

import components  # noqa: F401  (first: the OpenMP wait policy must be set before torch loads)
import numpy as np
import pytest

from components.env.maps.grid_map import GridMap


def draw(*rows: str, start: tuple[int, int] = (0, 0), heading: int = 0,
         block_corner_cutting: bool = False) -> GridMap:
    """A map from rows of ``#`` (obstacle) and ``.`` (free)."""
    obstacles = np.array([[ch == "#" for ch in row] for row in rows], dtype=bool)
    return GridMap(obstacles, start, heading, "drawn", block_corner_cutting)


@pytest.fixture
def drawn_map():
    return draw


@pytest.fixture(scope="session")
def xvfb_display():
    """A virtual X display (``":N"``) from Xvfb for the whole session; skips when Xvfb is absent.

    ``.ci/run`` installs Debian's ``xvfb`` package first (``.ci/system-packages.sh``), so CI always has it.
    """
    import shutil
    import subprocess

    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (.ci/system-packages.sh installs it: Debian package xvfb)")
    read, write = os.pipe()
    proc = subprocess.Popen([exe, "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        proc.kill()
        pytest.fail("Xvfb started but reported no display number")
    try:
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(timeout=10)


# ---------------------------------------------------------------- studies (issue 10)
from pathlib import Path  # noqa: E402

import mlflow  # noqa: E402
import optuna  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.core.hydra_config import HydraConfig  # noqa: E402

STUDY_CONF = Path(__file__).resolve().parents[1] / "pipeline" / "conf"


def tiny_overrides(tmp: Path, **extra: str) -> list[str]:
    """A budget of seconds: 8 envs, 2048 frames, a 200-step cap (so random episodes finish, for ES)."""
    args = {"env.n_envs": "8", "env.max_steps": "200", "train.frames": "2048", "algo.config.frames_per_batch": "1024",
            "train.eval_every": "1", "train.progress": "false", "train.checkpoint_dir": str(tmp / "ckpt"),
            "tracking.uri": f"sqlite:///{tmp}/mlflow.db", "study.storage": f"sqlite:///{tmp}/optuna.db",
            "hydra.run.dir": str(tmp / "run")}
    args.update(extra)
    return [f"{k}={v}" for k, v in args.items()]


@pytest.fixture
def study_overrides():
    """``study_overrides(tmp, **extra)``: tiny-budget command-line overrides for a study."""
    return tiny_overrides


@pytest.fixture
def run_study(tmp_path, monkeypatch):
    """Run ``study=<name>`` in-process with tiny budgets; returns (summary, optuna study)."""
    monkeypatch.chdir(tmp_path)

    from pipeline.run import run_task

    def run(name: str, **extra: str):
        with initialize_config_dir(config_dir=str(STUDY_CONF), version_base=None):
            cfg = compose("config", overrides=[f"study={name}", *tiny_overrides(tmp_path, **extra)],
                          return_hydra_config=True)
        HydraConfig.instance().set_config(cfg)
        try:
            doc = run_task(cfg)
        finally:
            mlflow.end_run()
        return doc, optuna.load_study(study_name=name, storage=f"sqlite:///{tmp_path}/optuna.db")
    return run
