"""``DistanceCost``: a reward term for the metres travelled (a diagonal costs 1.41x a straight move)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.envs import Transform


class DistanceCost(Transform):
    """Adds ``-weight * distance / 0.5 m`` to the reward (one straight move costs ``weight``).

    The paper's reward counts tiles and turns but not metres, so a diagonal move is as
    cheap as a straight one, though it travels 1.41x as far. Distance is what a robot's
    battery and Table I count; this term lets the learner see it. It only changes the
    reward; the env's ``"distance"`` report, which the metrics use, is never touched.

    Args:
        weight: the cost of one straight move (>= 0).
        in_keys: the reward and the env's distance report.
        out_keys: the reward written back.
    """

    def __init__(self, weight: float = 0.2, *, in_keys: Sequence[str] | None = None,
                 out_keys: Sequence[str] | None = None) -> None:
        in_keys = list(in_keys) if in_keys is not None else ["reward", "distance"]
        out_keys = list(out_keys) if out_keys is not None else ["reward"]
        if len(in_keys) != 2 or len(out_keys) != 1:
            raise ValueError(f"expected in_keys (reward, distance) and one out_key, got {in_keys}, {out_keys}")
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight >= 0:
            raise ValueError(f"weight: expected a number >= 0, got {weight!r}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.weight = float(weight)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward_key, distance_key = self.in_keys
        reward = next_tensordict.get(reward_key)
        distance = next_tensordict.get(distance_key).to(reward.dtype)
        next_tensordict.set(self.out_keys[0], reward - (self.weight / 0.5) * distance)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return tensordict_reset

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError("DistanceCost works inside an env (it shapes the step reward); "
                           "expected use as an env transform, got a call on a stored batch")
