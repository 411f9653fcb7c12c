"""A straightforward single-env reference: one ``EnvBase`` (batch_size=[]), Python step.

The obvious way to write this env in TorchRL, kept only as the baseline that
``env_throughput.py`` measures the batched env against. Same rules as SPEC section 2.
"""

from __future__ import annotations

import math

import torch
from tensordict import TensorDict
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from components.env.constants import DELTAS
from components.env.maps.grid_map import GridMap


class ReferenceCleaningEnv(EnvBase):
    """One robot, one map; the state lives in Python lists and is copied into tensors."""

    def __init__(self, gmap: GridMap, max_steps: int = 500) -> None:
        super().__init__(batch_size=torch.Size([]))
        self.gmap, self.max_steps = gmap, max_steps
        h, w = gmap.shape
        self.observation_spec = Composite(
            grid=Bounded(0, 2, shape=(h, w), dtype=torch.int8),
            position=Bounded(0, max(h, w) - 1, shape=(2,), dtype=torch.int64),
            heading=Bounded(0, 7, shape=(), dtype=torch.int64),
        )
        self.action_spec = Categorical(8, shape=(), dtype=torch.int64)
        self.reward_spec = Unbounded(shape=(1,), dtype=torch.float32)

    def _obs(self) -> dict:
        return {"grid": torch.tensor(self.grid, dtype=torch.int8),
                "position": torch.tensor(self.pos), "heading": torch.tensor(self.heading)}

    def _reset(self, tensordict=None, **kwargs):
        g = self.gmap
        self.grid = [[0 if g.reachable[r, c] else 2 for c in range(g.width)] for r in range(g.height)]
        self.pos, self.heading, self.steps = list(g.start), g.heading, 0
        self.grid[self.pos[0]][self.pos[1]] = 1
        self.dirty = g.reachable_tiles - 1
        return TensorDict({**self._obs(), "done": torch.tensor([False]), "terminated": torch.tensor([False]),
                           "truncated": torch.tensor([False])}, batch_size=[])

    def _step(self, tensordict):
        a = int(tensordict["action"])
        d = abs(a - self.heading)
        turns = min(d, 8 - d)
        r, c = self.pos[0] + DELTAS[a][0], self.pos[1] + DELTAS[a][1]
        inside = 0 <= r < self.gmap.height and 0 <= c < self.gmap.width
        if not inside or self.grid[r][c] == 2:
            tile = -2.0
        else:
            tile = 0.0 if self.grid[r][c] == 0 else -1.0
            if self.grid[r][c] == 0:
                self.dirty -= 1
            self.grid[r][c] = 1
            self.pos = [r, c]
        self.heading, self.steps = a, self.steps + 1
        terminated = self.dirty == 0
        truncated = not terminated and self.steps >= self.max_steps
        return TensorDict({**self._obs(), "reward": torch.tensor([tile - 0.5 * turns]),
                           "done": torch.tensor([terminated or truncated]),
                           "terminated": torch.tensor([terminated]), "truncated": torch.tensor([truncated]),
                           "distance": torch.tensor([0.0 if tile == -2.0 else 0.5 * math.sqrt(1 + a % 2)])},
                          batch_size=[]).exclude("distance")

    def _set_seed(self, seed):
        torch.manual_seed(seed)
