"""The ``env`` section: the rooms, the step rules and the reward table, checked and typed."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, ListConfig, OmegaConf

from components.env.env import STARTS
from components.env.maps.errors import StartError
from components.env.maps.grid_map import GridMap
from components.env.maps.loader import load_map
from components.env.maps.suites import is_suite, training_room_seeds
from components.env.sensor import SENSOR_METRICS
from components.env.memory import BYTES_PER_ROW, BYTES_PER_TILE, available_memory_bytes, env_memory_bytes, gib
from pipeline.settings.errors import ConfigError, boolean, choice, positive_int

#: ``env.map`` value that trains on generated rooms (a new bank of rooms drawn by seed).
GENERATED = "generated"


@dataclass(frozen=True)
class Rewards:
    """The reward table (SPEC section 2): a tile entered by its state, and each 45-degree turn."""

    dirty: float
    clean: float
    obstacle: float
    per_turn: float


@dataclass(frozen=True)
class EnvSettings:
    """The ``env`` section.

    Attributes:
        map: ``env.map`` as given: a built-in room, a map file, ``generated`` or ``suite:<name>``.
        n_envs: batch size of the training env.
        max_steps: the episode cap.
        max_steps_given: whether ``env.max_steps`` was given on the command line (an
            evaluation then uses it as its cap instead of one sized by the room).
        start: ``fixed`` (each map's own start, or ``start_tile``) or ``random``.
        start_tile: the tile ``env.start=[row,col]`` names, else None.
        block_corner_cutting: also block a diagonal past an obstacle side tile.
        rewards: the reward table.
        generator: the room generator (only with ``map=generated``).
        generator_bank: how many generated rooms a training bank holds.
        device: torch device of every env.
        sensor_radius: the range sensor's radius in tiles, or None: the full map (``full``).
        sensor_metric: the sensor's footprint: ``lidar``, ``euclidean`` or ``chebyshev`` (docs/sensor.md).
    """

    map: str
    n_envs: int
    max_steps: int
    max_steps_given: bool
    start: str
    start_tile: tuple[int, int] | None
    block_corner_cutting: bool
    rewards: Rewards
    generator: Any | None
    generator_bank: int
    device: str
    sensor_radius: int | None = None
    sensor_metric: str = "lidar"

    def with_start(self, start: str) -> EnvSettings:
        """These settings with another start mode (the zero-shot rooms play their own start)."""
        return replace(self, start=start, start_tile=None if start == "random" else self.start_tile)

    def load(self, spec: str) -> GridMap:
        """The map ``spec`` names, with the tile ``env.start`` names as its start (heading kept): its
        reachable tiles, and the warning about those it cannot reach, follow that start.

        Raises:
            ConfigError: the tile is outside the map or on an obstacle.
            MapError, FileNotFoundError: a bad or missing map file.
        """
        try:
            return load_map(spec, start=self.start_tile)
        except StartError as err:
            raise ConfigError(f"env.start: {err}") from err

    def room(self) -> GridMap:
        """The one room ``env.map`` names, under the env's diagonal rule and with ``env.start``'s tile.

        Raises:
            ConfigError: ``env.map`` names no single room, or a bad ``env.start`` tile.
            MapError, FileNotFoundError: a bad or missing map file.
        """
        if is_suite(self.map) or self.map == GENERATED:
            raise ConfigError(f"env.map: expected a built-in room or a map file here, got {self.map!r}")
        return self.load(self.map).with_rule(self.block_corner_cutting)


def parse_start(value: object) -> tuple[str, tuple[int, int] | None]:
    """``env.start`` as (mode, tile): a start mode, or ``[row,col]`` (mode ``fixed``, the tile).

    Raises:
        ConfigError: neither one of the start modes nor two integers >= 0.
    """
    if isinstance(value, str) and value in STARTS:
        return value, None
    if isinstance(value, (ListConfig, Sequence)) and not isinstance(value, str) and len(value) == 2 \
            and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value):
        return "fixed", (int(value[0]), int(value[1]))
    raise ConfigError(f"env.start: expected one of {list(STARTS)} or a tile [row,col] of integers >= 0, "
                      f"got {value!r}")


def _map_spec(value: object) -> str:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"env.map: expected a built-in room name, a map file, {GENERATED!r} or suite:<name>, "
                          f"got {value!r}")
    return value


def _sensor(section: Any) -> tuple[int | None, str]:
    """``env.sensor`` as (radius or None for the full map, metric); ``env.sensor=full`` is the full map."""
    if section is None or section == "full":
        return None, "lidar"
    if not OmegaConf.is_dict(section):
        raise ConfigError(f"env.sensor: expected 'full' or a mapping such as {{radius: 4, metric: lidar}} "
                          f"(env.sensor.radius=4), got {section!r}")
    radius, metric = section.get("radius", "full"), section.get("metric", "lidar")
    if radius in ("full", None):
        radius = None
    elif isinstance(radius, bool) or not isinstance(radius, int) or radius < 1:
        raise ConfigError(f"env.sensor.radius: expected 'full' or a range in tiles >= 1, got {radius!r}")
    return radius, choice(metric, "env.sensor.metric", SENSOR_METRICS)


def _reward(value: object, key: str) -> float:
    # Any float, NaN included: a NaN reward is how the tests make a training diverge on purpose.
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key}: expected a number, got {value!r}")
    return float(value)


def instantiate_node(node: Any, key: str) -> Any:
    """Hydra's ``instantiate`` with a constructor's refusal reported as a ConfigError naming ``key``."""
    try:
        return instantiate(node)
    except InstantiationException as err:
        raise ConfigError(f"{key}: {err.__cause__ or err}") from err


def load_env(section: DictConfig, device: str, *, max_steps_given: bool = False) -> EnvSettings:
    """The checked ``env`` section (``device``: the root key, already checked)."""
    start, tile = parse_start(section.start)
    spec = _map_spec(section.map)
    radius, metric = _sensor(section.get("sensor"))
    rewards = section.rewards
    table = Rewards(*(_reward(rewards[k], f"env.rewards.{k}") for k in ("dirty", "clean", "obstacle", "per_turn")))
    return EnvSettings(
        map=spec, n_envs=positive_int(section.n_envs, "env.n_envs"),
        max_steps=positive_int(section.max_steps, "env.max_steps"), max_steps_given=max_steps_given,
        start=start, start_tile=tile,
        block_corner_cutting=boolean(section.block_corner_cutting, "env.block_corner_cutting"),
        rewards=table,  # type: ignore[arg-type]
        generator=instantiate_node(section.generator, "env.generator") if spec == GENERATED else None,
        generator_bank=positive_int(section.generator_bank, "env.generator_bank"), device=device,
        sensor_radius=radius, sensor_metric=metric)


def training_maps(env: EnvSettings, seed: int) -> tuple[GridMap, ...]:
    """The maps training rows hold: a built-in name, a file, or ``generated`` rooms.

    Generated room ``i`` is drawn from its own seed ``seed * 100_000 + i``
    (:func:`~components.env.maps.suites.training_room_seeds`), which never reaches the
    seeds of the evaluation suites (``env.map=suite:<name>``).

    Raises:
        ConfigError: a suite, or a start tile with generated rooms.
        MapError, FileNotFoundError: a bad or missing map file.
    """
    if is_suite(env.map):
        raise ConfigError(f"env.map: {env.map!r} is an evaluation suite (task=evaluate); train on a room, "
                          f"a map file or {GENERATED!r}")
    if env.map != GENERATED:
        return (env.load(env.map),)
    if env.start_tile is not None:
        raise ConfigError(f"env.start: a tile needs one map, got env.map={GENERATED!r} (a new room each reset); "
                          "expected env.start=fixed or random")
    try:
        seeds = training_room_seeds(seed, env.generator_bank)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    return tuple(env.generator(np.random.default_rng(s)) for s in seeds)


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
