"""``FullGridObservation``: the paper's original PPO input, every tile's (x, y, r)."""

from __future__ import annotations

from typing import ClassVar

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded

from components.transforms.ops.common import (
    GRID_KEY,
    REWARD_UNKNOWN,
    StateObservation,
    batch_rows,
    reads_known,
    tile_table,
)


class FullGridObservation(StateObservation):
    """Per tile its coordinates and tile reward, the robot's tile marked (paper Fig. 6).

    The size grows with the map: ``3 * H * W`` values (75 on 5x5, 147 on 7x7, as the
    paper), which is why this input fails from 7x7 on.

    Adds (observation, at reset and every step):
        ``"full_grid"`` float32 ``[N, 3 * H * W]``: for every tile in reading order (row 0
        first, left to right) the triple ``(x, y, r)``: ``x = col / (W - 1)`` and
        ``y = row / (H - 1)`` in ``[0, 1]`` (raw ``col`` and ``row`` with
        ``normalize=False``), ``r`` the tile reward (dirty ``reward_dirty`` 0, clean
        ``reward_clean`` -1, obstacle or padding ``reward_obstacle`` -2). The robot's
        position is encoded inside these 75 values, not beside them: its tile's ``r`` reads
        ``robot_value`` (default +1, distinct from every default tile reward; the robot's
        tile is always clean, so nothing is lost). On the known map of an env with a range
        sensor, a tile never seen reads ``reward_unknown`` (-0.5).
    Reads:
        ``"grid"`` (``"known"`` when the env has a range sensor) and ``"position"`` of
        ``CleaningEnv``.

    Args:
        normalize: coordinates in ``[0, 1]`` (True) or raw tile indices (False).
        robot_value: the ``r`` of the robot's tile.
        reward_dirty, reward_clean, reward_obstacle: tile values; None reads the parent
            env's reward table (the constants' defaults when detached).
        reward_unknown: the ``r`` of a tile never seen (known map only), distinct from the
            tile values and ``robot_value``.
        in_keys: the grid and position keys (None: the map key follows the env,
            ``StateObservation``).
        out_keys: the one output key.
    """

    #: Its name in run params and tables (``variant.full_grid.<arg>``).
    short_name: ClassVar[str] = "full_grid"

    def __init__(self, *, normalize: bool = True, robot_value: float = 1.0, reward_dirty: float | None = None,
                 reward_clean: float | None = None, reward_obstacle: float | None = None,
                 reward_unknown: float = REWARD_UNKNOWN, in_keys: Sequence[str] | None = None,
                 out_keys: Sequence[str] | None = None) -> None:
        given_in_keys = in_keys
        in_keys = list(in_keys) if in_keys is not None else [GRID_KEY, "position"]
        out_keys = list(out_keys) if out_keys is not None else ["full_grid"]
        if len(in_keys) != 2 or len(out_keys) != 1:
            raise ValueError(f"expected 2 in_keys (grid, position) and 1 out_key, got in_keys={in_keys}, "
                             f"out_keys={out_keys}")
        if isinstance(robot_value, bool) or not isinstance(robot_value, (int, float)):
            raise TypeError(f"robot_value: expected a number, got {type(robot_value).__name__}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.follow_env_map(given_in_keys)
        self.normalize = bool(normalize)
        self.robot_value = float(robot_value)
        self._given = (reward_dirty, reward_clean, reward_obstacle)
        self.reward_unknown = float(reward_unknown)
        self._cache: dict[tuple, torch.Tensor] = {}

    @property
    def policy_keys(self) -> list[str]:
        """The keys a policy reads, in order (what ``make_transforms`` concatenates)."""
        return list(self.out_keys)

    def _coords(self, h: int, w: int, device: torch.device) -> torch.Tensor:
        """``[H * W, 2]`` float32 ``(x, y)`` of every tile in reading order."""
        key = ("xy", h, w, device)
        if key not in self._cache:
            rows, cols = torch.meshgrid(torch.arange(h, device=device), torch.arange(w, device=device),
                                        indexing="ij")
            xy = torch.stack((cols.reshape(-1), rows.reshape(-1)), dim=-1).to(torch.float32)
            if self.normalize:
                xy = xy / torch.tensor([max(w - 1, 1), max(h - 1, 1)], dtype=torch.float32, device=device)
            self._cache[key] = xy
        return self._cache[key]

    def _values(self, device: torch.device) -> torch.Tensor:
        """The ``r`` of each map code (float32 on ``device``)."""
        values = tile_table(self, self._given, self.reward_unknown)
        if reads_known(self) and self.reward_unknown == self.robot_value:
            raise ValueError(f"reward_unknown: expected a value other than robot_value {self.robot_value}, "
                             f"got {self.reward_unknown}")
        key = ("values", values, device)
        if key not in self._cache:
            self._cache[key] = torch.tensor(values, dtype=torch.float32, device=device)
        return self._cache[key]

    def _compute(self, grid: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        lead, (h, w) = grid.shape[:-2], grid.shape[-2:]
        grid = grid.reshape(-1, h * w)
        pos = pos.reshape(-1, 2)
        n = grid.shape[0]
        r = self._values(grid.device)[grid.long()]
        r[torch.arange(n, device=grid.device), pos[:, 0] * w + pos[:, 1]] = self.robot_value
        xy = self._coords(h, w, grid.device).expand(n, h * w, 2)
        return torch.cat((xy, r.unsqueeze(-1)), dim=-1).reshape(*lead, 3 * h * w)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        grid_key, pos_key = self.in_keys
        out = self._compute(batch_rows(next_tensordict, grid_key), batch_rows(next_tensordict, pos_key))
        next_tensordict.set(self.out_keys[0], out)
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        h, w = observation_spec[self.in_keys[0]].shape[-2:]
        observation_spec[self.out_keys[0]] = Unbounded(shape=(*observation_spec.shape, 3 * h * w),
                                                       dtype=torch.float32, device=observation_spec.device)
        return observation_spec
