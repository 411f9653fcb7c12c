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


@pytest.fixture(autouse=True)
def _tracking_uri_kept():
    """``mlflow.set_tracking_uri`` exports ``MLFLOW_TRACKING_URI``: a test that calls it must not
    point every later test's subprocesses (and their default store) at its own store."""
    before = os.environ.get("MLFLOW_TRACKING_URI")
    yield
    if before is None:
        os.environ.pop("MLFLOW_TRACKING_URI", None)
    else:
        os.environ["MLFLOW_TRACKING_URI"] = before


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
            "hydra.run.dir": str(tmp / "run"),
            "eval.max_steps": "100"}  # zero-shot episodes of an untrained policy end here, not at the room's cap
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


# --- A store made the way a user makes one: a tiny ablation study, the main job, an evaluation.
# Built once a session through the real command line (``python -m pipeline.run``) into one
# SQLite store, for the tests that read every run back (the schema) and the browser test of
# the MLflow UI. (Here and not in tests/pipeline/conftest.py: a second module named conftest
# would shadow this one for the tests that import ``draw`` from it.)
import subprocess  # noqa: E402
import sys  # noqa: E402
from dataclasses import dataclass  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
#: The ablation's variants here: one whose input cannot read the zero-shot map, one that can.
VARIANTS = "[original,no_es]"
ZERO_SHOT_MAP = "kitchen12x8"


@dataclass
class UserStore:
    folder: Path
    uri: str
    outputs: dict[str, str]


def _run(folder: Path, args: list[str]) -> str:
    proc = subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=folder, capture_output=True, text=True,
                          timeout=900, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout + proc.stderr


@pytest.fixture(scope="session")
def user_store(tmp_path_factory) -> UserStore:
    """``study=ablation`` (original and no_es, seeds 0 and 1, zero-shot on kitchen12x8), ``study=shaping``
    (two trials, seeds 0 and 1, zero-shot on the first room of suite:dev), the main job and
    ``task=evaluate``, tiny budgets, one store (``outputs``: what each command printed)."""
    folder = tmp_path_factory.mktemp("user_store")
    uri = f"sqlite:///{folder}/mlflow.db"
    # The room is named, not left to the defaults: the study's names and the UI test's links read it.
    common = {"env.map": "empty5x5", "env.start": "fixed", "env.n_envs": "8", "env.max_steps": "200",
              "train.frames": "2048", "algo.config.frames_per_batch": "1024",
              "train.eval_every": "1", "train.progress": "false", "train.checkpoint_dir": str(folder / "ckpt"),
              "tracking.uri": uri}  # tracking.system_metrics: the default (off)
    # An untrained policy plays its zero-shot room to the cap: 2 steps a tile is cap enough here.
    zero_shot = {"study.zero_shot_steps_per_tile": "2", "train.eval_policies": "[policy]"}
    study = {**common, **zero_shot, "study": "ablation", "study.variants": VARIANTS, "study.seeds": "[0,1]",
             "study.zero_shot_map": ZERO_SHOT_MAP, "study.zero_shot_episodes": "1",
             "study.storage": f"sqlite:///{folder}/optuna.db", "hydra.run.dir": str(folder / "study")}
    shaping = {**common, **zero_shot, "study": "shaping", "study.n_trials": "2", "study.seeds": "[0,1]",
               "study.zero_shot_rooms": "1", "study.zero_shot_episodes": "1",
               "study.storage": f"sqlite:///{folder}/optuna.db", "hydra.run.dir": str(folder / "shaping")}
    main = {**common, "train.eval_maps": "[empty5x5]", "train.eval_planners": "[random,zigzag]",
            "train.eval_episodes": "2", "train.target_steps": "null", "hydra.run.dir": str(folder / "main")}
    evaluate = {**common, "task": "evaluate", "env.map": "empty5x5", "eval.planners": "[random,zigzag]",
                "hydra.run.dir": str(folder / "evaluate")}
    outputs = {name: _run(folder, [f"{k}={v}" for k, v in args.items()])
               for name, args in (("study", study), ("shaping", shaping), ("main", main), ("evaluate", evaluate))}
    return UserStore(folder, uri, outputs)
