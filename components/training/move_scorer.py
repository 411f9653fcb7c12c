"""``MoveScorer``: a policy network that scores each move from the egocentric maps at its target.

The observation of ``variant=cleaner`` is the concatenation, in stack order, of
``LocalTileRewards(window)`` (tile rewards of the ``k x k`` window, then the heading
one-hot), ``DirtDistance`` (9 values) and ``CoarseMaps`` (the multi-scale maps). Instead of
one MLP over all of it, the scorer looks at each of the 8 moves through the same small
network: the 3 x 3 patch of tile rewards around the move's target and the two tiles
beyond it, the move's turn cost from the current heading, whether it is diagonal or along
a row, whether it brings the nearest dirt closer, and a context vector that a second
network reads from the whole observation. One set of weights for all moves acts like a
convolution evaluated at the 8 targets: what is learned about "east" holds for "north",
so it learns from few frames and transfers to rooms of any shape. Moves outside
``"action_mask"`` get probability 0 (``MaskedCategorical``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import MaskedCategorical, ProbabilisticActor, ValueOperator

from components.env.constants import DELTAS, N_HEADINGS, turn_units
from components.training.map_context import MapContext
from components.training.networks import mlp
from components.transforms.local_view import window_offsets

#: Sizes of the parts of the observation the scorer slices, after the tile window.
HEADING_SIZE, DIRT_SIZE = N_HEADINGS, 9
#: One-hot of the dirt-distance change of a move: -1, 0, +1, blocked (+2).
_DIRT_LEVELS = (-1.0, 0.0, 1.0, 2.0)


def _gather_index(window: int) -> torch.Tensor:
    """int64 ``[8, 11]``: for each move, where its target patch and the two tiles beyond lie
    in the flattened ``k x k`` window (centre = the robot)."""
    half = window // 2
    if half < 3:
        raise ValueError(f"window: expected an odd window >= 7 (the move patch reaches 3 tiles), got {window}")
    index = []
    for dr, dc in DELTAS:
        cells = [(dr + i, dc + j) for i in (-1, 0, 1) for j in (-1, 0, 1)]
        cells += [(2 * dr, 2 * dc), (3 * dr, 3 * dc)]
        index.append([(r + half) * window + (c + half) for r, c in cells])
    return torch.tensor(index, dtype=torch.int64)


def _patch_columns(window: int) -> torch.Tensor:
    """int64 ``[8, 11]``: :func:`_gather_index` as columns of the ``LocalTileRewards`` values
    with the robot's own tile appended last (column ``k*k - 1``)."""
    half = window // 2
    column = {(int(r) + half) * window + (int(c) + half): i for i, (r, c) in enumerate(window_offsets(window))}
    centre = window * window - 1
    return torch.tensor([[column.get(int(f), centre) for f in row] for row in _gather_index(window)],
                        dtype=torch.int64)


class MoveScorer(nn.Module):
    """``observation [..., D] -> logits [..., 8]``, one shared network per move.

    Args:
        obs_dim: ``D``, the observation size (checked against the parts below).
        window: the ``LocalTileRewards`` window ``k`` (odd, >= 7).
        hidden: hidden sizes of the per-move network.
        context: size of the context vector read from the whole observation.
        centre_value: the tile reward the robot's own tile counts as (clean).
        turn_penalty: subtracted from a move's logit per 45-degree turn it needs (a fixed
            prior, not learned; 0 leaves the learned scores as they are).
        map_cnn: channels of a CNN over the ``CoarseMaps`` maps (every value after
            ``DirtDistance``'s) in the context network
            (:class:`~components.training.map_context.MapContext`); empty: an MLP reads
            the whole observation.
        map_window: with ``map_cnn``, the maps' side in blocks.
    """

    def __init__(self, obs_dim: int, window: int = 7, hidden: Sequence[int] = (64, 64), context: int = 32,
                 centre_value: float = -1.0, turn_penalty: float = 0.0, map_cnn: Sequence[int] = (),
                 map_window: int = 5) -> None:
        super().__init__()
        self.window = int(window)
        self.tiles = self.window * self.window - 1
        if obs_dim < self.tiles + HEADING_SIZE + DIRT_SIZE:
            raise ValueError(f"obs_dim: expected at least {self.tiles + HEADING_SIZE + DIRT_SIZE} values "
                             f"(LocalTileRewards({self.window}), heading, DirtDistance), got {obs_dim}")
        self.obs_dim = int(obs_dim)
        self.centre_value = float(centre_value)
        self.register_buffer("gather", _patch_columns(self.window).reshape(-1), persistent=False)
        turns = torch.zeros(N_HEADINGS, N_HEADINGS, 5)
        for a in range(N_HEADINGS):
            for h in range(N_HEADINGS):
                turns[a, h, turn_units(h, a)] = 1.0
        self.register_buffer("turns", turns, persistent=False)
        self.turn_penalty = float(turn_penalty)
        # [heading, move]: the 45-degree turns a move needs from a heading.
        self.register_buffer("turn_cost", turns.permute(1, 0, 2) @ torch.arange(5.0), persistent=False)
        static = torch.tensor([[a % 2, float(a in (0, 4))] for a in range(N_HEADINGS)], dtype=torch.float32)
        self.register_buffer("static", static, persistent=False)
        self.register_buffer("levels", torch.tensor(_DIRT_LEVELS), persistent=False)
        hidden = [int(h) for h in hidden]
        if not hidden:
            raise ValueError("hidden: expected at least one hidden layer, got []")
        # The first layer is linear in [move features, context]: the context's share is the
        # same for all 8 moves, so it is computed once per state (8x fewer products).
        maps = obs_dim - self.tiles - HEADING_SIZE - DIRT_SIZE
        reader = (MapContext(obs_dim, maps, map_window, map_cnn, context) if map_cnn
                  else mlp(obs_dim, context, [64], "relu"))
        self.context = nn.Sequential(reader, nn.ReLU(), nn.Linear(context, hidden[0]))
        self.move_in = nn.Linear(11 + 5 + 2 + len(_DIRT_LEVELS), hidden[0])
        self.score = nn.Sequential(nn.ReLU(), mlp(hidden[0], 1, hidden[1:], "relu"))

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        lead = observation.shape[:-1]
        obs = observation.reshape(-1, observation.shape[-1])
        b = obs.shape[0]
        tiles = nn.functional.pad(obs[:, :self.tiles], (0, 1), value=self.centre_value)
        heading = obs[:, self.tiles:self.tiles + HEADING_SIZE]
        dirt = obs[:, self.tiles + HEADING_SIZE:self.tiles + HEADING_SIZE + 8]
        patch = tiles.index_select(1, self.gather).reshape(b, N_HEADINGS, 11)  # [B, 8, 11]
        turn = torch.einsum("bh,ahk->bak", heading, self.turns)          # [B, 8, 5]
        level = (dirt.unsqueeze(-1) == self.levels).to(obs.dtype)       # [B, 8, 4]
        static = self.static.unsqueeze(0).expand(b, -1, -1)
        first = self.move_in(torch.cat((patch, turn, static, level), dim=-1)) + self.context(obs).unsqueeze(1)
        logits = self.score(first).squeeze(-1)
        if self.turn_penalty:
            logits = logits - self.turn_penalty * (heading @ self.turn_cost)
        return logits.reshape(*lead, N_HEADINGS)


@contextmanager
def learned_scores_only(module: nn.Module) -> Iterator[None]:
    """Every ``MoveScorer`` in ``module`` without its turn penalty, for fitting its scores to a
    teacher: with the penalty on, cloning would learn to cancel it."""
    scorers = [m for m in module.modules() if isinstance(m, MoveScorer)]
    saved = [m.turn_penalty for m in scorers]
    for m in scorers:
        m.turn_penalty = 0.0
    try:
        yield
    finally:
        for m, penalty in zip(scorers, saved):
            m.turn_penalty = penalty


def make_scorer_actor(obs_dim: int, action_spec: TensorSpec | None = None, *, window: int = 7,
                      hidden: Sequence[int] = (64, 64), context: int = 32, obs_key: str = "observation",
                      mask_key: str = "action_mask", **scorer: Any) -> ProbabilisticActor:
    """A masked categorical policy over ``MoveScorer`` logits (reads ``obs_key`` and ``mask_key``);
    ``scorer`` holds the other ``MoveScorer`` arguments (``turn_penalty``, ``map_cnn``, ...)."""
    net = TensorDictModule(MoveScorer(obs_dim, window, hidden, context, **scorer), in_keys=[obs_key],
                           out_keys=["logits"])
    return ProbabilisticActor(net, in_keys={"logits": "logits", "mask": mask_key},
                              distribution_class=MaskedCategorical, return_log_prob=True, spec=action_spec)


class ScorerNetworks:
    """The ``PPOConfig.networks`` factory of ``variant=cleaner``: scorer actor, MLP critic.

    Args:
        window, hidden, context, turn_penalty, map_cnn: ``MoveScorer`` settings.
        critic_hidden: hidden sizes of the state-value MLP.
    """

    kind = "move_scorer"

    def __init__(self, window: int = 7, hidden: Sequence[int] = (64, 64), context: int = 32,
                 critic_hidden: Sequence[int] = (128, 128), turn_penalty: float = 0.0,
                 map_cnn: Sequence[int] = ()) -> None:
        self.window, self.context = int(window), int(context)
        self.hidden, self.critic_hidden = tuple(int(h) for h in hidden), tuple(int(h) for h in critic_hidden)
        self.turn_penalty, self.map_cnn = float(turn_penalty), tuple(int(c) for c in map_cnn)

    def actor(self, obs_dim: int, action_spec: TensorSpec | None) -> ProbabilisticActor:
        return self.actor_from_spec({**self.spec(), "obs_dim": obs_dim}, action_spec)

    def critic(self, obs_dim: int) -> ValueOperator:
        return ValueOperator(mlp(obs_dim, 1, list(self.critic_hidden), "relu"), in_keys=["observation"])

    def spec(self) -> dict[str, Any]:
        """What ``policy.build_network`` needs to rebuild the actor from a checkpoint."""
        spec = {"kind": self.kind, "window": self.window, "hidden": list(self.hidden), "context": self.context}
        if self.turn_penalty:
            spec["turn_penalty"] = self.turn_penalty
        if self.map_cnn:
            spec["map_cnn"] = list(self.map_cnn)
        return spec

    @classmethod
    def actor_from_spec(cls, spec: Mapping[str, Any], action_spec: TensorSpec | None) -> ProbabilisticActor:
        return make_scorer_actor(int(spec["obs_dim"]), action_spec, window=int(spec["window"]),
                                 hidden=list(spec["hidden"]), context=int(spec["context"]),
                                 turn_penalty=float(spec.get("turn_penalty", 0.0)),
                                 map_cnn=[int(c) for c in spec.get("map_cnn", ())])
