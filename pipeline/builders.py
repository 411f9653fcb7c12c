"""Turn the Hydra config into components: maps, the transformed env, the trainer.

``DictConfig`` stops here: everything below receives plain, typed arguments.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import EnvBase, TransformedEnv

from components.env.maps.grid_map import GridMap
from components.env.maps.loader import load_map
from components.env.maps.suites import is_suite, training_room_seeds
from components.training.elite_hold import EliteHold
from components.transforms.compose import find_transform, make_transforms
from components.transforms.elite_set import EliteSet
from components.transforms.stacked_shaping import check_base
from pipeline.envs import apply_start, make_base_env, start_tile
from pipeline.errors import ConfigError

#: ``env.map`` value that trains on generated rooms (a new bank of rooms drawn by seed).
GENERATED = "generated"


def _instantiate(node: Any, key: str) -> Any:
    try:
        return instantiate(node)
    except InstantiationException as err:
        cause = err.__cause__ or err
        raise ConfigError(f"{key}: {cause}") from err


def training_maps(cfg: DictConfig) -> list[GridMap]:
    """The maps training rows hold: a built-in name, a file, or ``generated`` rooms.

    Generated room ``i`` is drawn from its own seed ``seed * 100_000 + i``
    (:func:`~components.env.maps.suites.training_room_seeds`), which never reaches the
    seeds of the evaluation suites (``env.map=suite:<name>``).
    """
    spec = str(cfg.env.map)
    if is_suite(spec):
        raise ConfigError(f"env.map: {spec!r} is an evaluation suite (task=evaluate); train on a room, "
                          f"a map file or {GENERATED!r}")
    if spec != GENERATED:
        return [apply_start(cfg.env, load_map(spec))]
    if start_tile(cfg.env) is not None:
        raise ConfigError(f"env.start: a tile needs one map, got env.map={GENERATED!r} (a new room each reset); "
                          "expected env.start=fixed or random")
    generator = _instantiate(cfg.env.generator, "env.generator")
    try:
        seeds = training_room_seeds(cfg.seed, cfg.env.generator_bank)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    return [generator(np.random.default_rng(s)) for s in seeds]


def check_shaping(cfg: DictConfig) -> None:
    """``shaping.base`` is checked under its own name, whatever the variant does with it."""
    try:
        check_base(cfg.shaping.base)
    except ValueError as err:
        raise ConfigError(f"shaping.{err}") from err


def make_env(cfg: DictConfig, maps: list[GridMap], *, n_envs: int | None = None, max_steps: int | None = None,
             seed: int = 0) -> TransformedEnv:
    """The variant's transform stack over a ``CleaningEnv`` of ``maps``."""
    check_shaping(cfg)
    base = make_base_env(cfg.env, maps, n_envs=n_envs, max_steps=max_steps, seed=seed, device=str(cfg.device),
                         map_sampling="random" if len(maps) > 1 else "cycle")
    transforms = _instantiate(cfg.variant.transforms, f"variant={cfg.variant.name}")
    try:
        return TransformedEnv(base, make_transforms(list(transforms)))
    except (TypeError, ValueError) as err:
        raise ConfigError(f"variant={cfg.variant.name}: {err}") from err


def elite_marker(cfg: DictConfig, env: EnvBase) -> EliteHold | None:
    """ES when the variant learns only from finished episodes: an ``EliteHold`` over the env's rows."""
    if not bool(cfg.variant.elite):
        return None
    es = find_transform(env, EliteSet)
    if es is None:
        raise ConfigError(f"variant={cfg.variant.name}: elite is true but the stack has no EliteSet transform")
    done_key, trunc_key, term_key, _ = es.in_keys
    return EliteHold(int(env.batch_size[0]), done_key=done_key, truncated_key=trunc_key, terminated_key=term_key)


def make_trainer(cfg: DictConfig, env: EnvBase):
    """The algorithm named by ``algo`` (its ``trainer`` and ``config`` ``_target_`` entries)."""
    config = _instantiate(cfg.algo.config, f"algo={cfg.algo.name}")
    factory = _instantiate(cfg.algo.trainer, f"algo={cfg.algo.name}")
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    return factory(obs_dim, env.action_spec, config, device=str(cfg.device))


def plain(cfg: DictConfig) -> dict:
    """The resolved config as plain containers (for checkpoints, params, results).

    The ``hydra`` node (present under the compose API) is left out: it is Hydra's, not the run's.
    """
    own = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    return OmegaConf.to_container(own, resolve=True)  # type: ignore[return-value]
