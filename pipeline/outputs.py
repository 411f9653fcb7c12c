"""Where a task writes its files: the Hydra run dir (``hydra.run.dir=DIR``)."""

from __future__ import annotations

from pathlib import Path

from hydra.core.hydra_config import HydraConfig


def output_dir(default: str | Path = "outputs/latest") -> Path:
    """The Hydra run's output folder; ``default`` when called outside ``@hydra.main``."""
    path = Path(HydraConfig.get().runtime.output_dir) if HydraConfig.initialized() else Path(default)
    path.mkdir(parents=True, exist_ok=True)
    return path
