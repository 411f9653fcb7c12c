"""Trained policies shipped with the package: weights plus a model card each.

``eval.planners=[cleaner]`` runs the shipped learned cleaner (``cleaner.pt``, card in
``MODEL_CARD.md``) without a checkpoint path. ``python -m pipeline.ship_policy`` makes such
a file from a training checkpoint.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped_policies() -> list[str]:
    """Names of the shipped policies (``<name>.pt`` files in this package)."""
    return sorted(p.name[:-3] for p in resources.files(__name__).iterdir() if p.name.endswith(".pt"))


def shipped_policy_path(name: str) -> Path:
    """The weights file of a shipped policy.

    Raises:
        ValueError: no shipped policy of that name.
    """
    names = shipped_policies()
    if name not in names:
        raise ValueError(f"shipped policy: expected one of {names}, got {name!r}")
    return Path(str(resources.files(__name__).joinpath(f"{name}.pt")))
