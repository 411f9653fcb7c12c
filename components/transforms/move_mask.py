"""``MoveMask``: which of the 8 moves are possible, for a masked policy that never collides."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torchrl.data import Binary, Composite

from components.env.constants import N_HEADINGS
from components.transforms.ops import coverage_numba
from components.transforms.ops.common import GridPositionObservation, block_corner_cutting_of, flat_cpu


class MoveMask(GridPositionObservation):
    """The legal moves: True where the move's target is free (the env's diagonal rule).

    A policy that samples or takes its argmax among these moves only (TorchRL's
    ``MaskedCategorical``) never drives into furniture or the wall. Put TorchRL's
    ``ActionMask`` after it and the env's action spec is masked too, so random actions
    (``env.rand_step``, a collector's first frames) respect it as well.

    Adds (at reset and every step, not part of ``"observation"``):
        ``"action_mask"`` bool ``[N, 8]`` in action order (E, NE, N, NW, W, SW, S, SE).
        On the known map of a range sensor a move into a tile never seen counts as legal
        (it may be free; the bumper marks it if not). A sensor that sees all 8 neighbours
        (any Chebyshev radius, Euclidean from 2) leaves none unknown that the env's rule
        would let the robot enter, so there the mask is exact.
    Reads:
        ``"grid"`` (``"known"`` when the env has a range sensor) and ``"position"`` of
        ``CleaningEnv``.

    Args:
        block_corner_cutting: the diagonal rule; None reads the parent env's.
        in_keys: the grid and position keys (None: the map key follows the env,
            ``StateObservation``).
        out_keys: the one output key.
    """

    def __init__(self, *, block_corner_cutting: bool | None = None, in_keys: Sequence[str] | None = None,
                 out_keys: Sequence[str] | None = None) -> None:
        super().__init__(in_keys, out_keys, "action_mask")
        self._block_given = block_corner_cutting

    @property
    def acting_keys(self) -> list[str]:
        """Keys a policy reads beside ``"observation"`` (kept when a policy is evaluated)."""
        return list(self.out_keys)

    def compute(self, grid: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
        """bool ``[..., 8]`` of grids ``[..., H, W]`` at positions ``[..., 2]``."""
        lead, device, g, p = flat_cpu(grid, pos)
        out = torch.empty((g.shape[0], N_HEADINGS), dtype=torch.bool)
        block = block_corner_cutting_of(self, self._block_given)
        coverage_numba.move_mask_kernel(g.numpy(), p.numpy(), block, out.numpy())
        return out.reshape(*lead, N_HEADINGS).to(device)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[self.out_keys[0]] = Binary(n=N_HEADINGS, shape=(*observation_spec.shape, N_HEADINGS),
                                                    dtype=torch.bool, device=observation_spec.device)
        return observation_spec
