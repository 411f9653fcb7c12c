"""A transform stack's observations on plain tensors, for the fast greedy check.

:func:`supported_stack` reads the stack of a ``TransformedEnv`` over a ``CleaningEnv``;
:func:`bind_observers` returns, for a fixed :class:`BatchState`, one callable per
observation transform that writes that transform's keys from the state, exactly as its
``_call`` would, with no TensorDict:

- ``LocalTileRewards`` and ``NearestDirty`` on CPU (where their ``backend`` runs numba)
  call the numba kernels their ``_compute`` would pick, directly on numpy views of the
  state and on preallocated outputs (the settings a transform reads from its env, its
  tables and offsets, are resolved once per check);
- every other observation transform reading the env's own keys runs its own compute
  function (``_compute`` or ``compute``), which is also what the torch backend runs;
- transforms that change the reward only (RS, ``DistanceCost``, ``TimeCost``, ``DirtProgress``) or the
  action spec only (TorchRL's ``ActionMask``) are left out; ``EliteSet`` only adds its
  ``max_steps`` truncation; the stack must end in one ``CatTensors`` over the last dim.

Any other transform, or an observation transform reading other keys, makes the stack
unsupported (:func:`supported_stack` returns None; the caller falls back to the rollout).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from torchrl.envs import ActionMask, CatTensors, EnvBase, Transform, TransformedEnv

from components.env.env import CleaningEnv
from components.transforms.ops import observations_numba
from components.transforms.ops.common import GridPositionObservation, block_corner_cutting_of
from components.transforms.compose import _flatten
from components.transforms.dirt_progress import DirtProgress
from components.transforms.distance_cost import DistanceCost
from components.transforms.elite_set import EliteSet
from components.transforms.full_grid import FullGridObservation
from components.transforms.local_view import LocalTileRewards
from components.transforms.nearest_dirty import _MODES, NearestDirty
from components.transforms.stacked_shaping import StackedValueShaping
from components.transforms.time_cost import TimeCost

#: Transforms that change the reward or the action spec only: no observation depends on them.
REWARD_ONLY = (StackedValueShaping, DistanceCost, TimeCost, DirtProgress, ActionMask)
#: What one observation transform writes for the current state.
Observer = Callable[[], dict[str, torch.Tensor]]


@dataclass
class BatchState:
    """The state of every row, in fixed tensors that a check advances in place.

    Attributes:
        grid: int8 ``[N, H, W]``; ``pos`` int64 ``[N, 2]``; ``heading``, ``steps``, ``dirty``,
            ``map_id`` int64 ``[N]`` (as ``CleaningEnv`` keeps them).
        arrays: numpy views of the same tensors (CPU only; empty elsewhere).
    """

    grid: torch.Tensor
    pos: torch.Tensor
    heading: torch.Tensor
    steps: torch.Tensor
    dirty: torch.Tensor
    map_id: torch.Tensor
    arrays: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def like(cls, base: CleaningEnv) -> "BatchState":
        """Tensors of ``base``'s shapes, dtypes and device."""
        state = cls(*(torch.empty_like(t) for t in (base._grid, base._pos, base._heading, base._steps,
                                                    base._dirty, base._map_id)))
        if base.device.type == "cpu":
            state.arrays = {k: getattr(state, k).numpy() for k in ("grid", "pos", "heading", "steps", "dirty",
                                                                    "map_id")}
        return state

    def load(self, base: CleaningEnv) -> None:
        """Copy ``base``'s current state in (after its reset)."""
        for mine, theirs in zip((self.grid, self.pos, self.heading, self.steps, self.dirty, self.map_id),
                                (base._grid, base._pos, base._heading, base._steps, base._dirty, base._map_id)):
            mine.copy_(theirs)

    def store(self, base: CleaningEnv) -> None:
        """Leave ``base`` in this state (copies: the check reuses its tensors)."""
        base._grid, base._pos, base._heading = self.grid.clone(), self.pos.clone(), self.heading.clone()
        base._steps, base._dirty = self.steps.clone(), self.dirty.clone()


def _local_view(t: LocalTileRewards, s: BatchState, numba: bool) -> Observer:
    """``LocalTileRewards``: its numba kernel on the state's arrays (``numba``), else its ``_compute``."""
    out = list(t.out_keys)
    if not numba:
        def compute() -> dict[str, torch.Tensor]:
            rewards, onehot = t._compute(s.grid, s.pos, s.heading)
            return {out[0]: rewards} if onehot is None else {out[0]: rewards, out[1]: onehot}
        return compute
    values, block = t._settings(s.grid.device)
    n = s.grid.shape[0]
    rewards = torch.empty((n, t.size), dtype=torch.float32)
    onehot = torch.empty((n, 8 if t.with_heading else 0), dtype=torch.float32)
    result = {out[0]: rewards, **({out[1]: onehot} if t.with_heading else {})}
    a = s.arrays
    args = (a["grid"], a["pos"], a["heading"], values.numpy(), block, t._offsets_np, rewards.numpy(), onehot.numpy())

    def kernel() -> dict[str, torch.Tensor]:
        observations_numba.local_view_kernel(*args)
        return result
    return kernel


def _nearest_dirty(t: NearestDirty, s: BatchState, numba: bool) -> Observer:
    """``NearestDirty``: the kernels its ``_compute_numba`` picks, bound once (``numba``), else ``_compute``."""
    key = t.out_keys[0]
    if not numba:
        return lambda: {key: t._compute(s.grid, s.pos, s.map_id)}
    n, h, w = s.grid.shape
    out = torch.empty((n, t.size), dtype=torch.float32)
    a, o = s.arrays, out.numpy()
    mode, scale = _MODES[t.encoding], t.distance_scale
    block = block_corner_cutting_of(t, t._block_given)
    calls: list[tuple[Callable, tuple]] = []
    if t.metric == "euclidean":
        calls.append((observations_numba.nearest_by_offsets, (a["grid"], a["pos"], t._euclidean_offsets(h, w), block, mode,
                                                    scale, o)))
    else:
        tables = t.path_tables()
        if tables is not None:
            calls.append((observations_numba.nearest_by_table, (a["grid"].reshape(n, h * w), a["pos"], a["map_id"],
                                                      tables.order.numpy(), tables.dist.numpy(), w, mode, scale, o)))
        else:
            calls.append((observations_numba.nearest_by_bfs, (a["grid"], a["pos"], block, mode, scale, o)))
        if t.encoding == "step":
            calls.append((observations_numba.step_toward, (a["grid"], a["pos"], block, scale, o)))
    result = {key: out}

    def kernel() -> dict[str, torch.Tensor]:
        for fn, args in calls:
            fn(*args)
        return result
    return kernel


#: The observation transforms with a plain-tensor compute, and the env keys each must read.
OBSERVABLE: tuple[tuple[type, list[str]], ...] = (
    (LocalTileRewards, ["grid", "position", "heading"]), (NearestDirty, ["grid", "position", "map_id"]),
    (FullGridObservation, ["grid", "position"]), (GridPositionObservation, ["grid", "position"]))


def observable(t: Transform) -> bool:
    """Whether ``t`` is an observation transform of ``OBSERVABLE`` reading the env's own keys."""
    return any(isinstance(t, cls) and list(t.in_keys) == keys for cls, keys in OBSERVABLE)


def _observer(t: Transform, s: BatchState, cpu: bool) -> Observer:
    """The observer of an ``observable`` transform (kernels called directly where it runs numba)."""
    if isinstance(t, LocalTileRewards):
        return _local_view(t, s, cpu and t.backend in ("auto", "numba"))
    if isinstance(t, NearestDirty):
        return _nearest_dirty(t, s, cpu and t.backend in ("auto", "numba"))
    key = t.out_keys[0]
    if isinstance(t, FullGridObservation):
        return lambda: {key: t._compute(s.grid, s.pos)}
    return lambda: {key: t.compute(s.grid, s.pos)}


def supported_stack(env: EnvBase) -> tuple[list[Transform], CatTensors, int | None] | None:
    """The observation transforms, the final ``CatTensors`` and the ES cap (None: none) of
    ``env``'s stack, or None where the fast check does not apply (see the module docstring)."""
    if not isinstance(env, TransformedEnv) or type(env.base_env) is not CleaningEnv:
        return None
    if env.base_env.sensor is not None:  # the fast check steps the grid alone, not the known map
        return None
    transforms = _flatten(env.transform)
    if not transforms or not isinstance(transforms[-1], CatTensors) or transforms[-1].dim != -1:
        return None
    observing, cap = [], None
    for t in transforms[:-1]:
        if isinstance(t, EliteSet):
            if list(t.in_keys) != ["done", "truncated", "terminated", "step_count"]:
                return None
            if t.max_steps is not None:
                cap = t.max_steps if cap is None else min(cap, t.max_steps)
        elif isinstance(t, REWARD_ONLY):
            continue
        elif observable(t):
            observing.append(t)
        else:
            return None
    return observing, transforms[-1], cap


def bind_observers(transforms: list[Transform], state: BatchState) -> list[Observer]:
    """One observer per transform of ``supported_stack``, bound to ``state``.

    Args:
        transforms: the observation transforms, in stack order.
        state: the fixed state tensors they read (on CPU the numba kernels read its arrays).

    Raises:
        ValueError: a transform that is not ``observable``.
    """
    for t in transforms:
        if not observable(t):
            raise ValueError(f"expected an observation transform reading the env's own keys, got {t!r}")
    return [_observer(t, state, state.grid.device.type == "cpu") for t in transforms]
