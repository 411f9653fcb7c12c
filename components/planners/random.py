"""Random: go straight; at an obstacle or the wall, a random new heading (the paper's Random)."""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from components.env.constants import DELTAS, N_HEADINGS, OBSTACLE
from components.planners.base import PlannerContext

_DELTAS = torch.tensor(DELTAS, dtype=torch.int64)


class RandomPlanner(TensorDictModuleBase):
    """Keep the heading while the tile ahead is free; when it is an obstacle or the wall,
    turn to a heading drawn uniformly from the 7 others.

    The new heading may be blocked too: the robot then bumps (a collision), and draws
    again at the next step. This is the paper's Random ("move in a random direction when
    the obstacle appears while going straight"), whose travel distance on 20x20 was huge.
    It sees only the tile ahead (known from the grid), not which tiles are dirty, so it
    does not know when to stop: the env ends the episode when the room is clean.

    ``wander``: on an 8-heading grid a pure bounce can be trapped on a few lines for
    ever: on an empty 5x5 from a corner it only runs along the walls and the diagonals,
    and 4 tiles never get clean. So with probability ``wander`` a step also draws a new
    heading while the way ahead is free (default 2 %: every built-in room then gets clean
    within 100 steps a tile). ``wander=0`` is the pure bounce.

    Vectorised over the batch; draws come from the planner's own seeded generator, in row
    order, so a seed and a batch size give the same episodes.

    Args:
        seed: seed of the generator.
        wander: probability per step of a new heading with the way ahead free, in [0, 1].
        block_corner_cutting: the env's diagonal rule (a diagonal past an obstacle corner
            counts as blocked when True).
    """

    in_keys = ["grid", "position", "heading"]
    out_keys = ["action"]
    deterministic = False

    def __init__(self, seed: int = 0, wander: float = 0.02, block_corner_cutting: bool = False) -> None:
        super().__init__()
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise TypeError(f"seed: expected an int, got {seed!r}")
        if isinstance(wander, bool) or not isinstance(wander, (int, float)) or not 0.0 <= wander <= 1.0:
            raise ValueError(f"wander: expected a probability in [0, 1], got {wander!r}")
        self.seed = seed
        self.wander = float(wander)
        self.block_corner_cutting = bool(block_corner_cutting)
        self.generator = torch.Generator()
        self.generator.manual_seed(seed)

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "RandomPlanner":
        """The planner for an evaluation described by ``ctx``, seeded with ``ctx.seed``."""
        return cls(seed=params.pop("seed", ctx.seed), block_corner_cutting=ctx.block_corner_cutting, **params)

    def reset(self) -> None:
        """Restart the random stream from the seed."""
        self.generator.manual_seed(self.seed)

    def blocked(self, grid: torch.Tensor, position: torch.Tensor, heading: torch.Tensor) -> torch.Tensor:
        """bool ``[N]``: whether the move in ``heading`` from ``position`` is blocked."""
        n, h, w = grid.shape
        d = _DELTAS.to(grid.device)[heading]
        target = position + d
        r, c = target[:, 0], target[:, 1]
        outside = (r < 0) | (r >= h) | (c < 0) | (c >= w)
        rows = torch.arange(n, device=grid.device)
        rc, cc = r.clamp(0, h - 1), c.clamp(0, w - 1)
        out = outside | (grid[rows, rc, cc] == OBSTACLE)
        if self.block_corner_cutting:
            diag = (d[:, 0] != 0) & (d[:, 1] != 0)
            side_a = grid[rows, position[:, 0], cc] == OBSTACLE
            side_b = grid[rows, rc, position[:, 1]] == OBSTACLE
            out = out | (diag & (side_a | side_b))
        return out

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        grid = tensordict.get("grid")
        position = tensordict.get("position")
        heading = tensordict.get("heading").reshape(-1).long()
        turn = self.blocked(grid, position, heading).cpu()
        if self.wander > 0:
            turn = turn | (torch.rand(turn.shape, generator=self.generator) < self.wander)
        action = heading.cpu().clone()
        k = int(turn.sum())
        if k:
            offset = torch.randint(1, N_HEADINGS, (k,), generator=self.generator)
            action[turn] = (action[turn] + offset) % N_HEADINGS
        tensordict.set("action", action.to(tensordict.device))
        return tensordict
