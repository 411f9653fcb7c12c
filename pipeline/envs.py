"""Build the base ``CleaningEnv`` from the ``env`` section of the config."""

from __future__ import annotations

from collections.abc import Sequence

from omegaconf import DictConfig, ListConfig

from components.env.env import STARTS, CleaningEnv
from components.env.maps.errors import MapError
from components.env.maps.grid_map import GridMap
from components.env.memory import BYTES_PER_ROW, BYTES_PER_TILE, available_memory_bytes, env_memory_bytes, gib
from pipeline.errors import ConfigError, positive_int


def start_tile(env_cfg: DictConfig) -> tuple[int, int] | None:
    """``env.start`` as a ``(row, col)`` tile when it names one (``env.start=[row,col]``), else None.

    Raises:
        ConfigError: neither one of the start modes nor two integers >= 0.
    """
    value = env_cfg.start
    if isinstance(value, str) and value in STARTS:
        return None
    if isinstance(value, (ListConfig, Sequence)) and not isinstance(value, str) and len(value) == 2 \
            and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value):
        return (int(value[0]), int(value[1]))
    raise ConfigError(f"env.start: expected one of {list(STARTS)} or a tile [row,col] of integers >= 0, "
                      f"got {value!r}")


def start_mode(env_cfg: DictConfig) -> str:
    """The env's start mode: ``env.start``, or ``"fixed"`` when it names a tile (the map carries it)."""
    return "fixed" if start_tile(env_cfg) is not None else str(env_cfg.start)


def apply_start(env_cfg: DictConfig, gmap: GridMap) -> GridMap:
    """``gmap`` with the tile ``env.start`` names as its start (heading kept); unchanged otherwise.

    Raises:
        ConfigError: the tile is outside the map or on an obstacle.
    """
    tile = start_tile(env_cfg)
    if tile is None:
        return gmap
    try:
        return gmap.with_start(tile)
    except MapError as err:
        raise ConfigError(f"env.start: {err}") from err


def check_memory(n_envs: int, maps: Sequence[GridMap]) -> None:
    """Refuse ``n_envs`` rows of the largest of ``maps`` when their estimated memory exceeds what is free.

    Raises:
        ConfigError: one line naming the estimate, what is free and how many rows would fit.
    """
    tiles = max(int(m.obstacles.size) for m in maps)
    need, free = env_memory_bytes(n_envs, tiles), available_memory_bytes()
    if free is None or need <= free:
        return
    h, w = max((m.obstacles.shape for m in maps), key=lambda s: s[0] * s[1])
    fits = free // env_memory_bytes(1, tiles)
    raise ConfigError(f"env.n_envs: {n_envs} rows of a {h}x{w} map need about {gib(need)} (estimated at "
                      f"{BYTES_PER_TILE} bytes a tile and {BYTES_PER_ROW} a row), more than the {gib(free)} free "
                      f"here; expected at most about {fits} rows")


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
    check_memory(n, maps if isinstance(maps, (list, tuple)) else [maps])
    rewards = env_cfg.rewards
    try:
        return CleaningEnv(
            maps, n, max_steps=cap, start=start_mode(env_cfg), map_sampling=map_sampling,
            block_corner_cutting=bool(env_cfg.block_corner_cutting),
            reward_dirty=float(rewards.dirty), reward_clean=float(rewards.clean),
            reward_obstacle=float(rewards.obstacle), reward_per_turn=float(rewards.per_turn),
            device=device, seed=seed,
        )
    except (ValueError, TypeError) as err:
        raise ConfigError(f"env: {err}") from err
