"""What the notebooks share: the command line's config and tasks, called from Python.

A notebook runs the same tasks as ``python -m pipeline.run`` with the same ``key=value``
overrides, and keeps its runs where the command line keeps them (by default the
repository's ``mlflow.db``, ``checkpoints/``, ``optuna.db``), so a run from either is read
back by the other.

Example:
    >>> from pipeline import notebook as nb
    >>> doc = nb.run("task=train", "train.frames=100000", work_dir="/tmp/nb")  # doctest: +SKIP
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "pipeline" / "conf"


def work_dir(path: str | Path | None = None) -> Path:
    """Where runs, checkpoints and studies go: ``path``, else the repository's root."""
    out = Path(path) if path is not None else ROOT
    out.mkdir(parents=True, exist_ok=True)
    return out.resolve()


def tracking_uri(uri: str | None = None, work: str | Path | None = None) -> str:
    """The MLflow store: ``uri``, ``$MLFLOW_TRACKING_URI``, or ``mlflow.db`` in :func:`work_dir`."""
    return uri or os.environ.get("MLFLOW_TRACKING_URI") or f"sqlite:///{work_dir(work) / 'mlflow.db'}"


def config(*overrides: str, work: str | Path | None = None, uri: str | None = None,
           run: str = "notebook") -> DictConfig:
    """The config ``python -m pipeline.run *overrides`` would get, with paths under ``work``.

    The tracking store, checkpoints, the Optuna storage and the output folder
    (``<work>/outputs/<run>``) point into ``work`` unless the overrides set them.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.hydra_config import HydraConfig

    base = work_dir(work)
    given = {o.split("=", 1)[0].lstrip("+~") for o in overrides}
    defaults = {"tracking.uri": tracking_uri(uri, base), "train.checkpoint_dir": str(base / "checkpoints"),
                "hydra.run.dir": str(base / "outputs" / run), "train.progress": "false"}
    studies = [o for o in overrides if o == "task=study" or (o.startswith("study=") and o != "study=none")]
    if studies:  # only a study's config has a storage
        defaults["study.storage"] = f"sqlite:///{base / 'optuna.db'}"
    extra = [f"{k}={v}" for k, v in defaults.items() if k not in given]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=[*overrides, *extra], return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)  # so tasks find their output folder
    return cfg


def run(*overrides: str, work: str | Path | None = None, uri: str | None = None, run: str = "notebook") -> Any:
    """Run the task of ``config(*overrides, ...)`` and return what it returns (its metrics)."""
    import mlflow

    from pipeline.run import run_task

    try:
        return run_task(config(*overrides, work=work, uri=uri, run=run))
    finally:
        if mlflow.active_run() is not None:  # a failed task must not leave a run open
            mlflow.end_run("FAILED")
