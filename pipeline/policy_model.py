"""The trained policy in the model registry: a stable name per algorithm and variant, tags, input described."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig
from torchrl.envs import EnvBase

from components.tracking.mlflow_run import TrackedRun
from components.tracking.models import log_policy_model, registered_name
from components.transforms.compose import policy_keys
from pipeline.params import variant_params


def describe_input(cfg: DictConfig, env: EnvBase, obs_dim: int) -> str:
    """What the network reads: width, the variant's parts in order, and their settings."""
    parts = [t for t in getattr(env.transform, "transforms", [env.transform]) if getattr(t, "policy_keys", None)]
    keys = policy_keys(parts)
    settings = {k: v for k, v in variant_params(cfg).items() if k.count(".") == 2}
    return (f"Input: float32 [B, {obs_dim}], the concatenation of {', '.join(keys)} (variant={cfg.variant.name}: "
            f"{variant_params(cfg)['variant.transforms']}; {settings}). Output: [B, 8], one value per heading "
            f"0..7 counter-clockwise from east (logits for PPO, Q-values for DQN); act with argmax or sample. "
            f"Trained on {cfg.env.map} with {cfg.algo.name}, seed {cfg.seed}.")


def log_policy(cfg: DictConfig, trainer, env: EnvBase, tracker: TrackedRun) -> str:
    """Log the acting network in the run and register it as ``<prefix>-<algo>-<variant>``; returns that name."""
    name = registered_name(str(cfg.tracking.get("model_prefix") or "cleaning-robot"), str(cfg.algo.name),
                           str(cfg.variant.name))
    tags = {"variant": cfg.variant.name, "algo": cfg.algo.name, "training_map": Path(str(cfg.env.map)).stem,
            "observation_size": trainer.obs_dim, "run_name": tracker.run_name, "seed": cfg.seed}
    log_policy_model(trainer.network, trainer.obs_dim, name=name, tags=tags,
                     register=bool(cfg.tracking.get("register_model", True)),
                     description=describe_input(cfg, env, trainer.obs_dim))
    tracker.set_tags({"model_name": name})
    return name
