"""Small settings and parts for the collector tests: 8 rows of 5x5 rooms, 128-frame batches."""

from __future__ import annotations

from pathlib import Path

import torch
from hydra import compose, initialize_config_dir

from pipeline.build import elite_marker, make_env, make_trainer
from pipeline.settings.load import Settings, load_settings

CONF = Path(__file__).resolve().parents[3] / "pipeline" / "conf"


def tiny_settings(tmp: Path, *overrides: str) -> Settings:
    args = ["env.n_envs=8", "env.max_steps=40", "algo.config.frames_per_batch=128", "algo.config.minibatch_size=64",
            "train.frames=1024", "train.progress=false", "train.eval_every=0", f"train.checkpoint_dir={tmp}",
            *overrides]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return load_settings(compose("config", overrides=args))


def learner(settings: Settings):
    """The learner's side of a run: its env (specs, counters), trainer and ES hold."""
    torch.manual_seed(settings.seed)
    env = make_env(settings, settings.maps, seed=settings.seed)
    return env, make_trainer(settings, env), elite_marker(settings, env)


def force_action(trainer, action: int) -> None:
    """Make the actor pick ``action`` whatever it sees: zero output weights, a large bias."""
    last = [m for m in trainer.actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.fill_(-50.0)
        last.bias[action] = 50.0


def workers_acting_on(batches, collection, sent: int, action: int, tries: int = 8) -> set[int]:
    """The workers whose frames stamped ``sent`` or later (the weights sent after the change)
    all took ``action``, over the next batches until both workers showed such frames."""
    from components.training.collectors.per_worker import worker_of
    from components.training.collectors.versioned_policy import VERSION_KEY

    fresh_from: set[int] = set()
    for _ in range(tries):
        batch = next(batches)
        stamps = batch[VERSION_KEY]
        lag = collection.metrics["collect/policy_lag_mean"]
        assert abs(lag - (collection.policy.version - stamps).float().mean().item()) < 1e-6
        assert batch["action"][stamps >= sent].eq(action).all()  # stamped: acted with the weights sent
        if (stamps >= sent).any():
            fresh_from.add(worker_of(batch))
        if fresh_from == {0, 1}:
            break
    return fresh_from
