"""``train.warm_start``: behaviour cloning on a planner's paths before PPO (the learned cleaner's recipe).

With ``train.warm_start.planner=tour`` a fresh training run first plays that planner (with
``train.warm_start.planner_settings`` over its registry settings) on
``train.warm_start.rooms`` of its own training rooms (random starts, the variant's
observation transforms), fits the actor to its actions, and only then starts PPO. Resumed
runs skip it: their weights are already past it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import torch

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import TransformedEnv

from components.env.maps.grid_map import GridMap
from components.training.behaviour_cloning import CloneConfig, clone_policy, collect_demonstrations
from components.training.dagger import collect_on_policy
from components.training.move_scorer import learned_scores_only
from components.transforms.compose import make_transforms
from pipeline.envs import make_base_env
from pipeline.errors import ConfigError, positive_int

log = logging.getLogger(__name__)


def _demo_env(cfg: DictConfig, maps: list[GridMap], seed: int) -> TransformedEnv:
    cap = 50 * max(m.reachable_tiles for m in maps)
    base = make_base_env(cfg.env, maps, n_envs=len(maps), max_steps=cap, seed=seed, device=str(cfg.device))
    return TransformedEnv(base, make_transforms(list(instantiate(cfg.variant.transforms))))


def _with_teacher_settings(cfg: DictConfig, name: str, settings: DictConfig | None) -> DictConfig:
    """``cfg`` with ``train.warm_start.planner_settings`` laid over the teacher's registry entry
    (the registry's own ``planners.<name>``, used by every report, stays as it is)."""
    if not settings:
        return cfg
    if name not in (cfg.get("planners") or {}):
        return cfg  # build_planners names the unknown planner
    teacher = OmegaConf.merge(cfg.planners[name], settings)
    return OmegaConf.merge(cfg, {"planners": {name: teacher}})


def _dagger(cfg: DictConfig, trainer, expert, maps: list[GridMap], demos, rounds: int,
            config: CloneConfig) -> tuple[object, dict[str, float]]:
    """``rounds`` of DAgger: the clone drives (argmax, turn penalty on, as deployed) from the
    demonstrations' own starts, the teacher labels each state, and the clone is refitted on
    everything gathered so far."""
    result: dict[str, float] = {}
    for i in range(rounds):
        t0 = time.perf_counter()
        # A clone that loops would run to the demo env's cap of 50 steps a tile; 4 steps a
        # tile holds every state a useful episode visits.
        extra = collect_on_policy(_demo_env(cfg, maps, int(cfg.seed) + 2), trainer.actor, expert,
                                  max_steps=4 * max(m.reachable_tiles for m in maps))
        demos = torch.cat([demos, extra])
        with learned_scores_only(trainer.actor):
            result = clone_policy(trainer.actor, demos, config)
        log.info("DAgger round %d: %d states labelled (%.0f s), %d in all, refitted to accuracy %.3f",
                 i + 1, extra.batch_size[0], time.perf_counter() - t0, demos.batch_size[0], result["accuracy"])
    result["dagger_rounds"] = float(rounds)
    return demos, result


def warm_start(cfg: DictConfig, trainer, maps: list[GridMap]) -> dict[str, float] | None:
    """Clone ``train.warm_start.planner``'s actions into ``trainer.actor``; None when not configured.

    Raises:
        ConfigError: an unknown planner, bad settings, or a trainer without an actor.
    """
    ws = cfg.train.get("warm_start")
    if not ws or not ws.get("planner"):
        return None
    from pipeline.evaluate import build_planners  # late: evaluate imports the training side too

    if not hasattr(trainer, "actor"):
        raise ConfigError(f"train.warm_start: expected an actor-critic algo (ppo), got algo={cfg.algo.name}")
    rooms = positive_int(ws.get("rooms", 48), "train.warm_start.rooms")
    try:
        config = CloneConfig(epochs=int(ws.get("epochs", 30)), batch_size=int(ws.get("batch_size", 1024)),
                             lr=float(ws.get("lr", 3e-3)))
    except ValueError as err:
        raise ConfigError(f"train.warm_start: {err}") from err
    planner = build_planners(_with_teacher_settings(cfg, str(ws.planner), ws.get("planner_settings")),
                             [str(ws.planner)])[str(ws.planner)]
    t0 = time.perf_counter()
    demos = collect_demonstrations(_demo_env(cfg, maps[:rooms], int(cfg.seed) + 2), planner)
    collect_s = time.perf_counter() - t0
    with learned_scores_only(trainer.actor):  # the turn penalty is a prior for acting, not a target
        result = clone_policy(trainer.actor, demos, config)
    rounds = int(ws.get("dagger_rounds", 0) or 0)
    if rounds:
        demos, result = _dagger(cfg, trainer, planner, maps[:rooms], demos, rounds,
                                replace(config, epochs=int(ws.get("dagger_epochs", config.epochs))))
    result.update(steps=float(demos.batch_size[0]), collect_s=collect_s, seconds=time.perf_counter() - t0)
    log.info("warm start: %d steps of %s on %d rooms (%.0f s), cloned to accuracy %.3f (%.0f s in all)",
             demos.batch_size[0], ws.planner, min(rooms, len(maps)), collect_s, result["accuracy"], result["seconds"])
    return result
