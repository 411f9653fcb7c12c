"""Helpers shared by the transforms: the base env, the tile-reward table, argument checks, and
which map an observation reads (the env's full ``"grid"``, or its sensor's ``"known"`` map)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase, Transform, TransformedEnv

from components.env.constants import REWARD_CLEAN, REWARD_DIRTY, REWARD_OBSTACLE

BACKENDS = ("auto", "numba", "torch")
#: The env's full map, and the known map of an env with a range sensor (``docs/sensor.md``).
GRID_KEY = "grid"
KNOWN_KEY = "known"
#: The default value of an unknown tile in the tile-reward inputs (TL, full grid): no known
#: tile reads it (0 dirty, -1 clean, -2 obstacle), and it is what entering a never-seen
#: tile would pay on average if a quarter of them were obstacles (the rest are dirty:
#: a tile the robot stood on has been seen).
REWARD_UNKNOWN = -0.5


def check_choice(name: str, value: str, allowed: Sequence[str]) -> str:
    """``value`` if it is one of ``allowed``; else ValueError naming the options."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}: expected one of {list(allowed)}, got {value!r}")
    return value


def base_env_of(transform: Transform) -> EnvBase | None:
    """The innermost env under ``transform`` (a ``CleaningEnv``), or None when detached."""
    env = transform.container
    while isinstance(env, TransformedEnv):
        env = env.base_env
    return env


def tile_values(transform: Transform, given: tuple[float | None, float | None, float | None],
                env: EnvBase | None = None) -> tuple[float, float, float]:
    """The (dirty, clean, obstacle) tile rewards: ``given`` where set, else the parent env's.

    The env's ``rewards`` attribute is ``(dirty, clean, obstacle, per_turn)``; without a
    parent env (a detached transform) the defaults of ``components.env.constants`` apply.
    """
    env = base_env_of(transform) if env is None else env
    env_rewards = getattr(env, "rewards", None)
    if env_rewards is not None:
        defaults = tuple(float(v) for v in env_rewards[:3])
    else:
        defaults = (REWARD_DIRTY, REWARD_CLEAN, REWARD_OBSTACLE)
    return tuple(float(d) if g is None else float(g) for g, d in zip(given, defaults))  # type: ignore[return-value]


def tile_table(transform: Transform, given: tuple[float | None, float | None, float | None], unknown: float,
               env: EnvBase | None = None) -> tuple[float, float, float, float]:
    """``tile_values`` and ``unknown``: the value of each map code, indexed by the code.

    Raises:
        ValueError: the transform reads the known map and ``unknown`` equals a known tile's value.
    """
    values = tile_values(transform, given, env)
    if reads_known(transform) and float(unknown) in values:
        raise ValueError(f"reward_unknown: expected a value no known tile has (dirty {values[0]}, clean "
                         f"{values[1]}, obstacle {values[2]}), got {float(unknown)}")
    return (*values, float(unknown))


def reads_known(transform: Transform) -> bool:
    """Whether ``transform``'s map input (its first in_key) is the sensor's known map."""
    return transform.in_keys[0] == KNOWN_KEY


def use_numba(backend: str, device: torch.device) -> bool:
    """Whether to run a numba kernel: ``"auto"`` picks numba on CPU, torch elsewhere."""
    if backend == "numba":
        if device.type != "cpu":
            raise ValueError(f"backend: expected 'torch' or 'auto' on device {device}, got 'numba' (CPU only)")
        return True
    return backend == "auto" and device.type == "cpu"


def block_corner_cutting_of(transform: Transform, given: bool | None, env: EnvBase | None = None) -> bool:
    """The diagonal rule: ``given`` where set, else the parent env's (False when detached)."""
    if given is not None:
        return bool(given)
    env = base_env_of(transform) if env is None else env
    return bool(getattr(env, "block_corner_cutting", False))


def batch_rows(tensordict: TensorDictBase, key: str) -> torch.Tensor:
    """The value of ``key`` in ``tensordict``; KeyError naming the transform input."""
    value = tensordict.get(key, None)
    if value is None:
        raise KeyError(f"expected key {key!r} from the env, got keys {list(tensordict.keys())}")
    return value


class StateObservation(Transform):
    """Base of the observation transforms: a pure function of the env's state (``_call``),
    computed at every reset and step, and on stored batches of any shape via ``forward``.

    The map a subclass reads is its first in_key. Where the subclass's ``in_keys`` were left
    to their default (``follow_env_map(given)`` in its ``__init__``), that key follows the
    base env as soon as the transform is put on one: ``"known"`` when the env has a range
    sensor, ``"grid"`` when it has none. So one stack (a variant) serves both settings,
    and with a sensor no input ever reads the full map. Given ``in_keys`` are kept.
    """

    def follow_env_map(self, given_in_keys: Sequence[str] | None) -> None:
        """Let the map key follow the base env when ``given_in_keys`` is None."""
        self._map_key_follows_env = given_in_keys is None

    def set_container(self, container: Transform | EnvBase) -> None:
        super().set_container(container)
        if not self.__dict__.get("_map_key_follows_env", False):
            return
        try:
            env = base_env_of(self)
        except (AttributeError, ValueError):  # inside a Compose on no env yet
            return
        if env is not None:
            key = KNOWN_KEY if getattr(env, "sensor", None) is not None else GRID_KEY
            if self.in_keys[0] != key:
                self.in_keys = [key, *self.in_keys[1:]]
                self._map_key_changed()

    def _map_key_changed(self) -> None:
        """Hook: drop what was derived from the previous map key (caches)."""

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Adds the keys to a stored batch of any batch shape (e.g. ``[N, T]``)."""
        return self._call(tensordict)

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)


class GridPositionObservation(StateObservation):
    """Base of the observations computed from the env's grid and position alone.

    Subclasses implement :meth:`compute` on ``[..., H, W]`` grids and ``[..., 2]`` positions;
    ``in_keys`` are the grid and position keys, ``out_keys[0]`` receives the result.

    Args:
        in_keys: the grid and position keys (None: ``["grid", "position"]``, the grid key
            following the env: ``"known"`` with a sensor).
        out_keys: the one output key (None: ``[default_out]``).
        default_out: the output key's default name.
    """

    def __init__(self, in_keys: Sequence[str] | None, out_keys: Sequence[str] | None, default_out: str) -> None:
        given = in_keys
        in_keys = list(in_keys) if in_keys is not None else [GRID_KEY, "position"]
        out_keys = list(out_keys) if out_keys is not None else [default_out]
        if len(in_keys) != 2 or len(out_keys) != 1:
            raise ValueError(f"expected in_keys (grid, position) and one out_key, got {in_keys}, {out_keys}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.follow_env_map(given)

    def compute(self, grid: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError(f"{type(self).__name__} must implement compute")

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        grid_key, pos_key = self.in_keys
        next_tensordict.set(self.out_keys[0], self.compute(batch_rows(next_tensordict, grid_key),
                                                           batch_rows(next_tensordict, pos_key)))
        return next_tensordict


def flat_cpu(grid: torch.Tensor, pos: torch.Tensor) -> tuple[torch.Size, torch.device, torch.Tensor, torch.Tensor]:
    """Leading shape, device, and ``[B, H, W]`` / ``[B, 2]`` contiguous CPU views for a numba kernel."""
    return (grid.shape[:-2], grid.device, grid.reshape(-1, *grid.shape[-2:]).cpu().contiguous(),
            pos.reshape(-1, 2).cpu().contiguous())
