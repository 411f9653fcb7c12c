"""A store made the way a user makes one: a tiny ablation study, the main job, an evaluation.

Built once a session through the real command line (``python -m pipeline.run``) into one
SQLite store, for the tests that read every run back (the schema) and the browser test of
the MLflow UI.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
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
    """``study=ablation`` (original and no_es, seed 0, zero-shot on kitchen12x8), the main job and
    ``task=evaluate``, tiny budgets, one store."""
    folder = tmp_path_factory.mktemp("user_store")
    uri = f"sqlite:///{folder}/mlflow.db"
    # The room is named, not left to the defaults: the study's names and the UI test's links read it.
    common = {"env.map": "empty5x5", "env.start": "fixed", "env.n_envs": "8", "env.max_steps": "200",
              "train.frames": "2048", "algo.config.frames_per_batch": "1024",
              "train.eval_every": "1", "train.progress": "false", "train.checkpoint_dir": str(folder / "ckpt"),
              "tracking.uri": uri, "tracking.system_metrics": "false"}
    study = {**common, "study": "ablation", "study.variants": VARIANTS, "study.seeds": "[0]",
             "study.zero_shot_map": ZERO_SHOT_MAP, "study.zero_shot_episodes": "1",
             "study.storage": f"sqlite:///{folder}/optuna.db", "hydra.run.dir": str(folder / "study")}
    main = {**common, "train.eval_maps": "[empty5x5]", "train.eval_planners": "[random,zigzag]",
            "train.eval_episodes": "2", "train.target_steps": "null", "hydra.run.dir": str(folder / "main")}
    evaluate = {**common, "task": "evaluate", "env.map": "empty5x5", "eval.planners": "[random,zigzag]",
                "hydra.run.dir": str(folder / "evaluate")}
    outputs = {name: _run(folder, [f"{k}={v}" for k, v in args.items()])
               for name, args in (("study", study), ("main", main), ("evaluate", evaluate))}
    return UserStore(folder, uri, outputs)
