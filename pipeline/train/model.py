"""The trained policy in the model registry: a stable name per algorithm and variant, tags, input described."""

from __future__ import annotations

from pathlib import Path

from torchrl.envs import EnvBase

from components.tracking.mlflow_run import TrackedRun
from components.tracking.models import log_policy_model, registered_name
from components.transforms.compose import policy_keys
from pipeline.settings.load import Settings


def describe_input(settings: Settings, env: EnvBase, obs_dim: int) -> str:
    """What the network reads: width, the variant's parts in order, and their settings."""
    parts = [t for t in getattr(env.transform, "transforms", [env.transform]) if getattr(t, "policy_keys", None)]
    keys = policy_keys(parts)
    params = settings.train_params
    variant = {k: v for k, v in params.items() if k.startswith("variant.") and k.count(".") == 2}
    return (f"Input: float32 [B, {obs_dim}], the concatenation of {', '.join(keys)} (variant={settings.variant.name}: "
            f"{params['variant.transforms']}; {variant}). Output: [B, 8], one value per heading "
            f"0..7 counter-clockwise from east (logits for PPO, Q-values for DQN); act with argmax or sample. "
            f"Trained on {settings.env.map} with {settings.algo.name}, seed {settings.seed}.")


def log_policy(settings: Settings, trainer, env: EnvBase, tracker: TrackedRun) -> str:
    """Log the acting network in the run and register it as ``<prefix>-<algo>-<variant>``; returns that name."""
    t = settings.tracking
    name = registered_name(t.model_prefix, settings.algo.name, settings.variant.name)
    tags = {"variant": settings.variant.name, "algo": settings.algo.name, "training_map": Path(settings.env.map).stem,
            "observation_size": trainer.obs_dim, "run_name": tracker.run_name, "seed": settings.seed}
    log_policy_model(trainer.network, trainer.obs_dim, name=name, tags=tags, register=t.register_model,
                     description=describe_input(settings, env, trainer.obs_dim))
    tracker.set_tags({"model_name": name})
    return name
