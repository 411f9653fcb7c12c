"""A bank of maps padded to one size, as the tensors the step kernels read."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from components.env.constants import DIRTY, OBSTACLE
from components.env.maps.grid_map import GridMap


@dataclass(frozen=True, eq=False)
class MapBank:
    """Maps of possibly different sizes, padded with obstacles to one ``(H, W)``.

    Attributes:
        maps: the maps, each re-checked for reachability under the env's diagonal rule.
        grid: int8 ``[M, H, W]``: each map's initial grid; reachable tiles dirty, every other
            tile (obstacles, padding, free tiles the start cannot reach) obstacle.
        reachable: int64 ``[M]``: reachable tile count of each map.
        start: int64 ``[M, 2]`` and ``heading`` int64 ``[M]``: each map's own start.
        free_index: int64 ``[M, F]``: flat indices of each map's reachable tiles, padded
            with 0 past ``reachable[m]`` (for random starts).
    """

    maps: tuple[GridMap, ...]
    grid: torch.Tensor
    reachable: torch.Tensor
    start: torch.Tensor
    heading: torch.Tensor
    free_index: torch.Tensor

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.grid.shape[1]), int(self.grid.shape[2]))

    def __len__(self) -> int:
        return len(self.maps)

    @classmethod
    def build(cls, maps: Sequence[GridMap], block_corner_cutting: bool = False,
              pad_to: tuple[int, int] | None = None, device: torch.device | str = "cpu") -> "MapBank":
        """Pad ``maps`` to one size and lay out their initial grids.

        Args:
            maps: one or more maps.
            block_corner_cutting: the env's diagonal rule, which decides reachability.
            pad_to: the padded ``(H, W)``; at least the largest map. Default: the largest map.
            device: where the tensors live.

        Raises:
            ValueError: no maps, a map that is not a GridMap, or ``pad_to`` smaller than a map.
        """
        maps = tuple(maps)
        if not maps:
            raise ValueError("expected at least one map, got none")
        for m in maps:
            if not isinstance(m, GridMap):
                raise TypeError(f"expected GridMap instances, got {type(m).__name__}")
        maps = tuple(m.with_rule(block_corner_cutting) for m in maps)
        h = max(m.height for m in maps)
        w = max(m.width for m in maps)
        if pad_to is not None:
            if pad_to[0] < h or pad_to[1] < w:
                raise ValueError(f"expected pad_to of at least ({h}, {w}) to hold every map, got {tuple(pad_to)}")
            h, w = int(pad_to[0]), int(pad_to[1])
        grid = np.full((len(maps), h, w), OBSTACLE, dtype=np.int8)
        counts = np.array([m.reachable_tiles for m in maps], dtype=np.int64)
        free_index = np.zeros((len(maps), int(counts.max())), dtype=np.int64)
        for i, m in enumerate(maps):
            grid[i, : m.height, : m.width][m.reachable] = DIRTY
            rows, cols = np.nonzero(m.reachable)
            free_index[i, : counts[i]] = rows * w + cols
        start = np.array([m.start for m in maps], dtype=np.int64)
        heading = np.array([m.heading for m in maps], dtype=np.int64)
        as_t = lambda a: torch.from_numpy(a).to(device)  # noqa: E731
        return cls(maps, as_t(grid), as_t(counts), as_t(start), as_t(heading), as_t(free_index))
