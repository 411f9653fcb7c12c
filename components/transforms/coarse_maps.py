"""``CoarseMaps``: egocentric multi-scale maps of dirt and obstacles around the robot."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torchrl.data import Bounded, Composite

from components.transforms.ops import coverage_numba
from components.transforms.ops.common import GridPositionObservation, flat_cpu, reads_known


class CoarseMaps(GridPositionObservation):
    """Where dirt and obstacles lie around the robot, at several scales (Jonnarth et al. 2024).

    For each scale ``s`` a ``k x k`` window of ``s x s`` blocks centred on the robot: the
    share of dirty tiles and the share of obstacle tiles in each block (outside the map
    counts as obstacle). Scales 3 and 9 with ``k = 5`` see 15 x 15 and 45 x 45 tiles: the
    room beyond the local window, in a size that does not grow with the map.

    Adds (observation, at reset and every step):
        ``"coarse_maps"`` float32 ``[N, S * C * k * k]`` in ``[0, 1]``: scale-major, then
        channel (dirty, obstacle; ``C = 2``), then block rows top first, then block
        columns. On the known map of a range sensor the shares count known tiles, and a
        third channel holds the share of unknown tiles (``C = 3``).
    Reads:
        ``"grid"`` (``"known"`` when the env has a range sensor) and ``"position"`` of
        ``CleaningEnv``.

    Args:
        scales: odd block sides, each >= 1.
        window: odd number ``k`` of blocks per side.
        in_keys: the grid and position keys (None: the map key follows the env,
            ``StateObservation``).
        out_keys: the one output key.
    """

    def __init__(self, scales: Sequence[int] = (3, 9), window: int = 5, *,
                 in_keys: Sequence[str] | None = None, out_keys: Sequence[str] | None = None) -> None:
        scales = list(scales)
        if not scales or any(isinstance(s, bool) or not isinstance(s, int) or s < 1 or s % 2 == 0 for s in scales):
            raise ValueError(f"scales: expected a non-empty list of odd integers >= 1, got {scales!r}")
        if isinstance(window, bool) or not isinstance(window, int) or window < 1 or window % 2 == 0:
            raise ValueError(f"window: expected an odd integer >= 1, got {window!r}")
        super().__init__(in_keys, out_keys, "coarse_maps")
        self.scales = tuple(scales)
        self.window = window
        self._scales_np = np.array(self.scales, dtype=np.int64)

    @property
    def policy_keys(self) -> list[str]:
        """The keys a policy reads (what ``make_transforms`` concatenates)."""
        return list(self.out_keys)

    @property
    def channels(self) -> int:
        """Maps per scale: dirty and obstacle, and unknown on the known map."""
        return 3 if reads_known(self) else 2

    @property
    def size(self) -> int:
        """Values per env: ``S * C * k * k``."""
        return len(self.scales) * self.channels * self.window * self.window

    def compute(self, grid: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        """``[..., size]`` maps of grids ``[..., H, W]`` at positions ``[..., 2]``."""
        lead, device, g, p = flat_cpu(grid, pos)
        k = self.window
        out = torch.empty((g.shape[0], len(self.scales), self.channels, k, k), dtype=torch.float32)
        coverage_numba.coarse_maps_kernel(g.numpy(), p.numpy(), self._scales_np, k, out.numpy())
        return out.reshape(*lead, self.size).to(device)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Bounded(0.0, 1.0, shape=(*observation_spec.shape, self.size),
                                                     dtype=torch.float32, device=observation_spec.device)
        return observation_spec
