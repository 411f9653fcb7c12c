"""Build the base ``CleaningEnv`` from the ``env`` section of the config."""

from __future__ import annotations

from omegaconf import DictConfig

from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap
from pipeline.errors import ConfigError, positive_int


def make_base_env(env_cfg: DictConfig, maps: GridMap | list[GridMap], *, n_envs: int | None = None,
                  max_steps: int | None = None, seed: int = 0, device: str = "cpu",
                  map_sampling: str = "cycle") -> CleaningEnv:
    """A ``CleaningEnv`` over ``maps`` with the rules of ``env_cfg``.

    Args:
        env_cfg: the ``env`` config section (n_envs, max_steps, start, rewards, ...).
        maps: the map(s) the rows hold.
        n_envs, max_steps: override the config's values (evaluation uses its own).
        seed: the env's seed.
        device: torch device.
        map_sampling: ``"cycle"`` or ``"random"`` (a map drawn at every reset).
    """
    n = positive_int(env_cfg.n_envs if n_envs is None else n_envs, "env.n_envs")
    cap = positive_int(env_cfg.max_steps if max_steps is None else max_steps, "env.max_steps")
    rewards = env_cfg.rewards
    try:
        return CleaningEnv(
            maps, n, max_steps=cap, start=str(env_cfg.start), map_sampling=map_sampling,
            block_corner_cutting=bool(env_cfg.block_corner_cutting),
            reward_dirty=float(rewards.dirty), reward_clean=float(rewards.clean),
            reward_obstacle=float(rewards.obstacle), reward_per_turn=float(rewards.per_turn),
            device=device, seed=seed,
        )
    except (ValueError, TypeError) as err:
        raise ConfigError(f"env: {err}") from err
