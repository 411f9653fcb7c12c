"""Behaviour cloning before RL: ``train.warm_start`` (a planner's paths cloned into the actor).

The teacher plays ``rooms`` of the training rooms; its states and actions are cloned into
the actor's learned scores (the turn penalty is a prior for acting, not a target). Optional
DAgger rounds let the clone drive while the teacher labels its states, then refit.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import torch
from torchrl.envs import TransformedEnv

from components.env.maps.grid_map import GridMap
from components.training.imitation.behaviour_cloning import CloneConfig, clone_policy, collect_demonstrations
from components.training.imitation.dagger import collect_on_policy
from components.training.move_scorer import learned_scores_only
from components.transforms.compose import make_transforms
from pipeline.build import base_env
from pipeline.settings.errors import ConfigError
from pipeline.settings.load import Settings

log = logging.getLogger(__name__)


def warm_start(settings: Settings, trainer, maps: tuple[GridMap, ...]) -> dict[str, float] | None:
    """Clone ``train.warm_start.planner``'s actions into ``trainer.actor``; None when not configured.

    Raises:
        ConfigError: a trainer without an actor (a value-based algorithm).
    """
    ws = settings.train.warm_start
    if ws is None:
        return None
    if not hasattr(trainer, "actor"):
        raise ConfigError(f"train.warm_start: expected an actor-critic algo (ppo), got algo={settings.algo.name}")
    teacher = settings.planners.with_settings(ws.planner, ws.planner_settings).build([ws.planner])[ws.planner]
    rooms = maps[:ws.rooms]
    t0 = time.perf_counter()
    demos = collect_demonstrations(_demo_env(settings, rooms, settings.seed + 2), teacher)
    collect_s = time.perf_counter() - t0
    with learned_scores_only(trainer.actor):  # the turn penalty is a prior for acting, not a target
        result = clone_policy(trainer.actor, demos, ws.clone)
    if ws.dagger_rounds:
        demos, result = _dagger(settings, trainer, teacher, rooms, demos, ws.dagger_rounds,
                                replace(ws.clone, epochs=ws.dagger_epochs))
    result.update(steps=float(demos.batch_size[0]), collect_s=collect_s, seconds=time.perf_counter() - t0)
    log.info("warm start: %d steps of %s on %d rooms (%.0f s), cloned to accuracy %.3f (%.0f s in all)",
             demos.batch_size[0], ws.planner, len(rooms), collect_s, result["accuracy"], result["seconds"])
    return result


def _demo_env(settings: Settings, maps: tuple[GridMap, ...], seed: int) -> TransformedEnv:
    cap = 50 * max(m.reachable_tiles for m in maps)
    base = base_env(settings.env, maps, n_envs=len(maps), max_steps=cap, seed=seed)
    return TransformedEnv(base, make_transforms(settings.variant.make_transforms()))


def _dagger(settings: Settings, trainer, expert, maps: tuple[GridMap, ...], demos, rounds: int,
            config: CloneConfig) -> tuple[object, dict[str, float]]:
    """``rounds`` of DAgger: the clone drives (argmax, turn penalty on, as deployed) from the
    demonstrations' own starts, the teacher labels each state, and the clone is refitted on
    everything gathered so far."""
    result: dict[str, float] = {}
    for i in range(rounds):
        t0 = time.perf_counter()
        # A clone that loops would run to the demo env's cap of 50 steps a tile; 4 steps a
        # tile holds every state a useful episode visits.
        extra = collect_on_policy(_demo_env(settings, maps, settings.seed + 2), trainer.actor, expert,
                                  max_steps=4 * max(m.reachable_tiles for m in maps))
        demos = torch.cat([demos, extra])
        with learned_scores_only(trainer.actor):
            result = clone_policy(trainer.actor, demos, config)
        log.info("DAgger round %d: %d states labelled (%.0f s), %d in all, refitted to accuracy %.3f",
                 i + 1, extra.batch_size[0], time.perf_counter() - t0, demos.batch_size[0], result["accuracy"])
    result["dagger_rounds"] = float(rounds)
    return demos, result
