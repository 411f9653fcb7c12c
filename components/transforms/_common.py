"""Helpers shared by the transforms: the base env, the tile-reward table, argument checks."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase, Transform, TransformedEnv

from components.env.constants import REWARD_CLEAN, REWARD_DIRTY, REWARD_OBSTACLE

BACKENDS = ("auto", "numba", "torch")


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
    computed at every reset and step, and on stored batches of any shape via ``forward``."""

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
        in_keys: the grid and position keys (None: ``["grid", "position"]``).
        out_keys: the one output key (None: ``[default_out]``).
        default_out: the output key's default name.
    """

    def __init__(self, in_keys: Sequence[str] | None, out_keys: Sequence[str] | None, default_out: str) -> None:
        in_keys = list(in_keys) if in_keys is not None else ["grid", "position"]
        out_keys = list(out_keys) if out_keys is not None else [default_out]
        if len(in_keys) != 2 or len(out_keys) != 1:
            raise ValueError(f"expected in_keys (grid, position) and one out_key, got {in_keys}, {out_keys}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)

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
