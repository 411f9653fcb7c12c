"""The trained policy as an MLflow model: logged in the run, registered under a stable name.

``mlflow.pytorch.load_model("models:/<name>/latest")`` brings back a plain torch network
``[B, obs_dim] float32 -> [B, 8]`` (action logits or Q-values, headings 0..7).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mlflow
from mlflow.tracking import MlflowClient
from torch import nn


def registered_name(prefix: str, algo: str, variant: str) -> str:
    """The registry name of a variant's policy: ``<prefix>-<algo>-<variant>`` (e.g. ``cleaning-robot-ppo-all``)."""
    return f"{prefix}-{algo}-{variant}"


def log_policy_model(model: nn.Module, obs_dim: int, *, name: str, register: bool = True,
                     tags: Mapping[str, Any] | None = None, description: str = "") -> str | None:
    """Log ``model`` in the active run as model ``name`` and, with ``register``, as a new version of ``name``.

    Args:
        model: the acting network ``[B, obs_dim] -> [B, 8]``.
        obs_dim: its input width (the input example is two rows of zeros of that width).
        name: the logged model's and the registered model's name.
        register: add a version to the model registry.
        tags: tags of the logged model and of the registered version (variant, algo, ...).
        description: what the input holds; becomes the version's description.

    Returns:
        The registered version (a string), or ``None`` when not registered.
    """
    import mlflow.pytorch
    import numpy as np
    import torch

    str_tags = {k: str(v) for k, v in (tags or {}).items()}
    # Two rows, so the exported graph keeps the batch dimension dynamic.
    example = np.zeros((2, obs_dim), dtype=np.float32)
    # Pinned requirements: inferring them costs seconds and gets the +cpu label wrong.
    info = mlflow.pytorch.log_model(model.eval(), name=name, input_example=example, tags=str_tags,
                                    pip_requirements=[f"torch=={torch.__version__.split('+')[0]}"],
                                    registered_model_name=name if register else None)
    version = getattr(info, "registered_model_version", None)
    if not register or version is None:
        return None
    client = MlflowClient()
    for key, value in str_tags.items():
        client.set_model_version_tag(name, str(version), key, value)
    if description:
        client.update_model_version(name, str(version), description=description)
        if not client.get_registered_model(name).description:
            client.update_registered_model(name, description=description)
    return str(version)
