"""What a short training collects and learns, digested: the fingerprint ``same_data.py`` compares.

``fingerprint(recipe, root)`` runs a short training of each recipe (``RECIPES``) through the
main job's parts (``make_env``, ``make_trainer``, ``elite_marker``, ``train_loop`` with greedy
checks, no MLflow) with the code under ``root``, and returns the digests of every collected
batch (all its keys, as the loop receives it from the collector), every batch the update
received, every update's losses (the exact floats), the greedy checks' results and the final
weights and optimiser state. Equal fingerprints, equal data.

The recipes: ``default`` (variant=all on generated furnished 5x5 rooms, DNUT ``step``),
``paper_literal`` (the stack ``vs_peers`` times) and ``cleaner`` (the learned cleaner's
``MoveScorer`` over a masked categorical, no ES, its KL anchor on; few small envs).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: Config overrides per recipe (a 100-step cap: truncations and terminations within the run).
RECIPES = {
    "default": ["env.max_steps=100"],
    "paper_literal": ["env.max_steps=100", "+experiment=paper_literal"],
    "cleaner": ["+experiment=cleaner", "train.warm_start=null", "algo.config.critic_warmup=2048",
                "algo.config.anchor_coeff=0.5", "env.n_envs=64", "env.max_steps=200",
                "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512", "env.generator_bank=8"],
}
ITERATIONS = 16


def _digest(tensors) -> str:
    digest = hashlib.sha256()
    for t in tensors:
        digest.update(t.detach().contiguous().cpu().numpy().tobytes())
    return digest.hexdigest()[:16]


def _batch_digest(batch) -> str:
    keys = sorted(batch.keys(include_nested=True, leaves_only=True), key=str)
    return f"{batch.numel()}:" + _digest(batch.get(k) for k in keys)


def _builders(cfg):
    """``(settings, maps, make_env, make_trainer, elite_marker)`` of the pipeline imported: today's config
    layer, or ``pipeline.builders`` in a tree from before it (issue 25), so old commits compare too."""
    try:
        from pipeline.build import elite_marker, make_env, make_trainer
        from pipeline.settings.load import load_settings
    except ImportError:
        from pipeline.builders import elite_marker, make_env, make_trainer, training_maps
        return cfg, training_maps(cfg), make_env, make_trainer, elite_marker
    settings = load_settings(cfg)
    return settings, settings.maps, make_env, make_trainer, elite_marker


def fingerprint(recipe: str, root: Path) -> dict:
    """Digests of one short training of ``recipe`` with the code under ``root``."""
    import torch
    from hydra import compose, initialize_config_dir

    from components.training import loop as loop_module
    from components.training.loop import LoopConfig, train_loop

    with initialize_config_dir(config_dir=str(root / "pipeline" / "conf"), version_base=None):
        cfg = compose("config", overrides=["train.progress=false", *RECIPES[recipe]])
    settings, maps, make_env, make_trainer, elite_marker = _builders(cfg)
    torch.manual_seed(int(cfg.seed))
    env = make_env(settings, maps, seed=int(cfg.seed))
    eval_env = make_env(settings, maps, n_envs=1 if len(maps) == 1 else 8, seed=int(cfg.seed) + 1)
    trainer = make_trainer(settings, env)
    elite = elite_marker(settings, env)
    seen: dict[str, list] = {"collected": [], "learned": [], "losses": [], "greedy": []}
    update = trainer.update

    def tapped_update(batch, *args, **kwargs):
        seen["learned"].append(_batch_digest(batch))
        losses = update(batch, *args, **kwargs)
        seen["losses"].append({k: float(v).hex() for k, v in sorted(losses.items())})
        return losses
    trainer.update = tapped_update
    learn = loop_module._learn

    def tapped_learn(batch, *args, **kwargs):  # every collected batch, all its keys
        seen["collected"].append(_batch_digest(batch))
        return learn(batch, *args, **kwargs)
    loop_module._learn = tapped_learn

    def on_metrics(metrics: dict, frames: int) -> None:
        seen["greedy"].append({k: float(v).hex() for k, v in sorted(metrics.items()) if k.startswith("greedy/")})

    frames = ITERATIONS * int(trainer.frames_per_batch)
    try:
        state = train_loop(env, trainer, LoopConfig(frames=frames, eval_every=2, progress=False),
                           eval_env=eval_env, elite=elite, on_metrics=on_metrics)
    finally:
        loop_module._learn = learn
    state_dict = trainer.state_dict()
    optim = state_dict["optim"]["state"]
    return {**seen, "episodes": state.episodes,
            "frames": state.frames,
            "weights": _digest([*state_dict["actor"].values(), *state_dict["critic"].values()]),
            "optim": _digest(t for s in optim.values() for t in s.values() if torch.is_tensor(t))}
