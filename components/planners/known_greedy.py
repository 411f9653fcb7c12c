"""``known_greedy``: an online planner that walks to the nearest known dirt, else the nearest frontier.

A batched, reactive baseline for rooms the robot has never seen (issue 27's first bar,
before the online planners of ``components/planners/online/``). It reads only what the
robot knows: the ``"dirt_distance"`` field that :class:`~components.transforms.dirt_distance.DirtDistance`
computes on the env's known map (moves to the nearest *known* dirty tile over known free
tiles, or, where none is known, to the nearest frontier target). Each step it takes a move
that brings that goal one move closer; among those, the one with the smallest turn from the
heading (then the lowest action), so it keeps going straight while the tile ahead is dirty.

With the full map (no sensor) it is the greedy nearest-dirty-tile rule with a turn
tie-break. Every step is a few tensor operations over the batch: no loop over rows.
"""

from __future__ import annotations

from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs import EnvBase, TransformedEnv

from components.env.constants import N_HEADINGS
from components.planners.base import PlannerContext

#: The ``"dirt_distance"`` column value of a move that brings the goal one move closer.
CLOSER = -1.0


def turn_units(heading: torch.Tensor) -> torch.Tensor:
    """``[N, 8]``: 45-degree turns from each row's ``heading`` to each action."""
    actions = torch.arange(N_HEADINGS, device=heading.device)
    d = (actions.unsqueeze(0) - heading.reshape(-1, 1)).remainder(N_HEADINGS)
    return torch.minimum(d, N_HEADINGS - d)


class KnownGreedyPlanner(TensorDictModuleBase):
    """Nearest known dirty tile, else nearest frontier, by path; the least turn breaks ties.

    Reads ``"dirt_distance"`` ``[N, 9]`` (its :meth:`wrap_env` adds the transform) and
    ``"heading"``; writes ``"action"`` int64 ``[N]``. A row with nothing left to do (all
    zeros) keeps its heading.

    Args:
        block_corner_cutting: the env's diagonal rule (the distance field follows it).
    """

    in_keys = ["dirt_distance", "heading"]
    out_keys = ["action"]
    deterministic = True

    def __init__(self, block_corner_cutting: bool = False) -> None:
        super().__init__()
        self.block_corner_cutting = bool(block_corner_cutting)

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "KnownGreedyPlanner":
        """The registry's factory (``planners.known_greedy``)."""
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def wrap_env(self, env: EnvBase) -> EnvBase:
        """``env`` with the ``DirtDistance`` transform (on the known map when it has a sensor)."""
        from components.transforms.dirt_distance import DirtDistance

        return TransformedEnv(env, DirtDistance(block_corner_cutting=self.block_corner_cutting))

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        field = tensordict.get("dirt_distance")[..., :N_HEADINGS]
        heading = tensordict.get("heading").reshape(-1).long()
        turns = turn_units(heading).to(field.dtype)
        # Closer moves score their turn count (0..4); others are pushed past every closer one.
        score = torch.where(field == CLOSER, turns, turns + 2 * N_HEADINGS)
        action = score.argmin(-1)
        idle = ~(field == CLOSER).any(-1)
        action = torch.where(idle, heading, action)
        tensordict.set("action", action.reshape(tensordict.batch_size))
        return tensordict
