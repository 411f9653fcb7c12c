"""``MapContext``: the scorer's context vector, with a small CNN over the coarse maps.

The observation of ``variant=cleaner`` ends with ``CoarseMaps``'s ``[S, 2, k, k]`` block
maps (dirt and obstacle shares at each scale). An MLP reads them as ``S * 2 * k * k``
unrelated numbers; a CNN reads them as images, with one set of weights for every block
position (Jonnarth et al., ICML 2024, read egocentric multi-scale maps this way).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from components.training.networks import mlp


class MapContext(nn.Module):
    """``observation [B, D] -> context [B, out]``: CNN features of the trailing maps, then an MLP.

    Args:
        obs_dim: ``D``.
        map_values: how many trailing values are the maps (``S * 2 * k * k``).
        map_window: ``k``, the maps' side in blocks.
        channels: output channels of each 3x3 convolution (``padding=1``, ReLU after each).
        out: size of the context vector.
        hidden: hidden sizes of the MLP over ``[the observation before the maps, CNN features]``.
    """

    def __init__(self, obs_dim: int, map_values: int, map_window: int, channels: Sequence[int], out: int,
                 hidden: Sequence[int] = (64,)) -> None:
        super().__init__()
        k = int(map_window)
        if k < 1 or map_values <= 0 or map_values % (k * k) or map_values >= obs_dim:
            raise ValueError(f"map_values: expected a positive multiple of map_window**2 = {k * k} below obs_dim "
                             f"{obs_dim}, got {map_values}")
        if not channels or any(int(c) < 1 for c in channels):
            raise ValueError(f"channels: expected one or more positive channel counts, got {list(channels)}")
        self.head, self.k, self.in_channels = obs_dim - map_values, k, map_values // (k * k)
        layers: list[nn.Module] = []
        previous = self.in_channels
        for c in channels:
            layers += [nn.Conv2d(previous, int(c), 3, padding=1), nn.ReLU()]
            previous = int(c)
        self.cnn = nn.Sequential(*layers, nn.Flatten())
        self.mlp = mlp(self.head + previous * k * k, out, list(hidden), "relu")

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        maps = obs[:, self.head:].reshape(obs.shape[0], self.in_channels, self.k, self.k)
        return self.mlp(torch.cat((obs[:, :self.head], self.cnn(maps)), dim=-1))
