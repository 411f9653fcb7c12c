"""``LocalTileRewards``: the paper's TL input, the tile rewards around the robot."""

from __future__ import annotations

from typing import ClassVar

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded

from components.env.constants import DELTAS, N_HEADINGS
from components.transforms.ops import observations_numba, observations_torch
from components.transforms.ops.common import (
    BACKENDS,
    GRID_KEY,
    REWARD_UNKNOWN,
    StateObservation,
    base_env_of,
    batch_rows,
    block_corner_cutting_of,
    check_choice,
    tile_table,
    use_numba,
)


def window_offsets(window: int) -> np.ndarray:
    """``(d_row, d_col)`` of every tile of a ``window x window`` square but the centre.

    The 8 action neighbours come first, in action order (E, NE, N, NW, W, SW, S, SE);
    then the rest of the window in reading order (top row first, left to right).
    """
    half = window // 2
    ring = [tuple(d) for d in DELTAS]
    rest = [(dr, dc) for dr in range(-half, half + 1) for dc in range(-half, half + 1)
            if (dr, dc) != (0, 0) and (dr, dc) not in ring]
    return np.array(ring + rest, dtype=np.int64)


class LocalTileRewards(StateObservation):
    """The tile reward of the tiles around the robot, plus its heading (paper Fig. 7).

    Fixed size whatever the map: this is what lets a policy trained on 5x5 run on 20x20.
    Each tile reads the reward the env would give for entering it: dirty ``reward_dirty``
    (0), clean ``reward_clean`` (-1), obstacle, wall or outside ``reward_obstacle`` (-2).
    A diagonal neighbour the env would block (``block_corner_cutting``) also reads the
    obstacle reward, so entry ``a`` is exactly the tile reward of action ``a``. On the
    known map of an env with a range sensor, a tile never seen reads ``reward_unknown``
    (-0.5), and a diagonal counts as blocked only by side tiles known to be obstacles.

    Adds (observation, at reset and every step):
        ``"local_rewards"`` float32 ``[N, k*k - 1]``: the 8 neighbours in action order
        (E, NE, N, NW, W, SW, S, SE), then, for ``window > 3``, the other tiles of the
        ``k x k`` window in reading order. ``"heading_onehot"`` float32 ``[N, 8]``: the
        heading one-hot, so the turn cost of every action is known (``heading=False``
        leaves it out).
    Reads:
        ``"grid"`` (``"known"`` when the env has a range sensor), ``"position"``,
        ``"heading"`` of ``CleaningEnv``.

    Args:
        window: odd side ``k >= 3`` of the square around the robot (3: the paper's 8 tiles).
        heading: also write the heading one-hot.
        reward_dirty, reward_clean, reward_obstacle: tile values; None reads the parent
            env's reward table (the constants' defaults when detached).
        reward_unknown: the value of a tile never seen (known map only); it must differ
            from the three tile values.
        block_corner_cutting: the diagonal rule; None reads the parent env's.
        in_keys: the grid, position and heading keys (None: the map key follows the env,
            ``StateObservation``).
        out_keys: the tile-reward key, then the heading key (when ``heading``).
        backend: ``"auto"`` (numba on CPU, torch elsewhere), ``"numba"`` or ``"torch"``.
    """

    #: Its name in run params and tables (``variant.tl.<arg>``).
    short_name: ClassVar[str] = "tl"

    def __init__(self, window: int = 3, *, heading: bool = True, reward_dirty: float | None = None,
                 reward_clean: float | None = None, reward_obstacle: float | None = None,
                 reward_unknown: float = REWARD_UNKNOWN, block_corner_cutting: bool | None = None,
                 in_keys: Sequence[str] | None = None, out_keys: Sequence[str] | None = None,
                 backend: str = "auto") -> None:
        if isinstance(window, bool) or not isinstance(window, int) or window < 3 or window % 2 == 0:
            raise ValueError(f"window: expected an odd integer >= 3, got {window!r}")
        given_in_keys = in_keys
        in_keys = list(in_keys) if in_keys is not None else [GRID_KEY, "position", "heading"]
        if len(in_keys) != 3:
            raise ValueError(f"in_keys: expected 3 keys (grid, position, heading), got {in_keys}")
        default_out = ["local_rewards", "heading_onehot"] if heading else ["local_rewards"]
        out_keys = list(out_keys) if out_keys is not None else default_out
        if len(out_keys) != len(default_out):
            raise ValueError(f"out_keys: expected {len(default_out)} keys, got {out_keys}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.follow_env_map(given_in_keys)
        self.window = window
        self.with_heading = bool(heading)
        self.backend = check_choice("backend", backend, BACKENDS)
        self._given = (reward_dirty, reward_clean, reward_obstacle)
        self.reward_unknown = float(reward_unknown)
        self._block_given = block_corner_cutting
        self._offsets = torch.from_numpy(window_offsets(window))
        self._offsets_np = self._offsets.numpy()
        self._settings_cache: tuple[tuple, torch.Tensor] | None = None

    @property
    def policy_keys(self) -> list[str]:
        """The keys a policy reads, in order (what ``make_transforms`` concatenates)."""
        return list(self.out_keys)

    @property
    def size(self) -> int:
        """Number of tile values per env, ``window**2 - 1``."""
        return self.window * self.window - 1

    def _map_key_changed(self) -> None:
        self._settings_cache = None

    def _settings(self, device: torch.device) -> tuple[torch.Tensor, bool]:
        """The value of each map code (float32 on ``device``) and the diagonal rule, cached per env."""
        env = base_env_of(self)
        key = (tile_table(self, self._given, self.reward_unknown, env),
               block_corner_cutting_of(self, self._block_given, env), device)
        cached = self._settings_cache
        if cached is None or cached[0] != key:
            cached = (key, torch.tensor(key[0], dtype=torch.float32, device=device))
            self._settings_cache = cached
        return cached[1], key[1]

    def _compute(self, grid: torch.Tensor, pos: torch.Tensor, heading: torch.Tensor
                 ) -> tuple[torch.Tensor, torch.Tensor | None]:
        lead = grid.shape[:-2]
        if grid.ndim != 3:
            grid = grid.reshape(-1, *grid.shape[-2:])
            pos, heading = pos.reshape(-1, 2), heading.reshape(-1)
        values, block = self._settings(grid.device)
        n = grid.shape[0]
        if use_numba(self.backend, grid.device):
            rewards = torch.empty((n, self.size), dtype=torch.float32)
            onehot = torch.empty((n, N_HEADINGS if self.with_heading else 0), dtype=torch.float32)
            observations_numba.local_view_kernel(grid.numpy(), pos.numpy(), heading.numpy(), values.numpy(), block,
                                       self._offsets_np, rewards.numpy(), onehot.numpy())
            onehot = onehot if self.with_heading else None
        else:
            if self._offsets.device != grid.device:
                self._offsets = self._offsets.to(grid.device)
            rewards, onehot = observations_torch.local_view(grid, pos, heading.long(), values, block, self._offsets,
                                                    self.with_heading)
        if len(lead) != 1:
            rewards = rewards.reshape(*lead, self.size)
            onehot = None if onehot is None else onehot.reshape(*lead, N_HEADINGS)
        return rewards, onehot

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        grid_key, pos_key, heading_key = self.in_keys
        rewards, onehot = self._compute(batch_rows(next_tensordict, grid_key),
                                        batch_rows(next_tensordict, pos_key),
                                        batch_rows(next_tensordict, heading_key))
        next_tensordict.set(self.out_keys[0], rewards)
        if onehot is not None:
            next_tensordict.set(self.out_keys[1], onehot)
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        shape, device = observation_spec.shape, observation_spec.device
        observation_spec[self.out_keys[0]] = Unbounded(shape=(*shape, self.size), dtype=torch.float32,
                                                       device=device)
        if self.with_heading:
            observation_spec[self.out_keys[1]] = Bounded(0.0, 1.0, shape=(*shape, N_HEADINGS),
                                                         dtype=torch.float32, device=device)
        return observation_spec
