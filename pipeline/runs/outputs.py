"""Where a task writes its files: the Hydra run dir (``hydra.run.dir=DIR``)."""

from __future__ import annotations

from pathlib import Path

from hydra.core.hydra_config import HydraConfig


def output_dir(default: str | Path = "outputs/latest") -> Path:
    """The Hydra run's output folder.

    Under ``@hydra.main`` that is the job's output dir; with Hydra's ``compose`` API
    (``return_hydra_config=True`` and ``HydraConfig.instance().set_config(cfg)``, as
    tests and notebooks do) it is ``hydra.run.dir``; else ``default``.
    """
    path = Path(default)
    if HydraConfig.initialized():
        hc = HydraConfig.get()
        runtime = hc.runtime.get("output_dir") if "output_dir" in hc.runtime else None
        path = Path(runtime or hc.run.dir)
    path.mkdir(parents=True, exist_ok=True)
    return path
