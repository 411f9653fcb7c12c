"""``DirtProgress``: a reward term for moving towards the nearest dirt (potential-based)."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from components.transforms.ops.common import batch_rows

#: Where the moves to the nearest dirt of the current state are kept between steps.
MOVES_KEY = "dirt_moves"


class DirtProgress(Transform):
    """Adds ``weight * (d(s) - gamma * d(s'))`` to the reward, ``d`` the moves to the nearest dirt.

    Potential-based shaping (Ng et al., 1999) with the potential ``-weight * d``: it pays
    for each move that brings dirt closer and charges for each that takes it away, and it
    leaves the optimal policy unchanged. ``d`` is read back from ``DirtDistance``'s
    squashed centre column ``x = d / (d + scale)`` (``d = scale * x / (1 - x)``), so this
    transform goes after it; 0 once the room is clean. It only changes the reward; the
    metrics never see it.

    Args:
        weight: the pay for one move closer (>= 0).
        gamma: the discount of the learner (the potential's).
        scale: ``DirtDistance``'s ``scale``; None (default) reads it from the
            ``DirtDistance`` before this transform that writes ``in_keys[1]``, so the two
            cannot disagree.
        in_keys: the reward and ``DirtDistance``'s output.
        out_keys: the reward written back.
    """

    def __init__(self, weight: float = 0.1, gamma: float = 0.99, scale: float | None = None, *,
                 in_keys: Sequence[str] | None = None, out_keys: Sequence[str] | None = None) -> None:
        in_keys = list(in_keys) if in_keys is not None else ["reward", "dirt_distance"]
        out_keys = list(out_keys) if out_keys is not None else ["reward"]
        if len(in_keys) != 2 or len(out_keys) != 1:
            raise ValueError(f"expected in_keys (reward, dirt_distance) and one out_key, got {in_keys}, {out_keys}")
        for name, value, low, high in (("weight", weight, 0.0, float("inf")), ("gamma", gamma, 0.0, 1.0)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
                raise ValueError(f"{name}: expected a number in [{low}, {high}], got {value!r}")
        if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0):
            raise ValueError(f"scale: expected a number > 0 or None (DirtDistance's own), got {scale!r}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.weight, self.gamma = float(weight), float(gamma)
        self.scale = None if scale is None else float(scale)

    def _dirt_scale(self) -> float:
        """``scale`` as given, else that of the ``DirtDistance`` writing ``in_keys[1]`` before this."""
        if self.scale is None:
            from components.transforms.dirt_distance import DirtDistance

            env = self.parent
            while env is not None and hasattr(env, "transform"):
                found = [t for t in env.transform if isinstance(t, DirtDistance) and t.out_keys[0] == self.in_keys[1]]
                if found:
                    self.scale = found[-1].scale
                    return self.scale
                env = env.base_env
            raise ValueError(f"DirtProgress: expected a DirtDistance writing {self.in_keys[1]!r} before it in the "
                             f"env's transforms, or scale=..., got neither")
        return self.scale

    def moves_to_dirt(self, dirt_distance: torch.Tensor) -> torch.Tensor:
        """``d`` from ``DirtDistance``'s centre column (0 where no dirt is left)."""
        x = dirt_distance[..., 8].clamp(0.0, 1.0 - 1e-6)
        return self._dirt_scale() * x / (1.0 - x)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward_key, dirt_key = self.in_keys
        reward = next_tensordict.get(reward_key)
        # The observation's own columns may be folded into "observation" by then; d(s) travels
        # in its own key from the reset or the step before.
        before = tensordict.get(MOVES_KEY)
        after = self.moves_to_dirt(batch_rows(next_tensordict, dirt_key))
        bonus = self.weight * (before - self.gamma * after)
        next_tensordict.set(self.out_keys[0], reward + bonus.reshape(reward.shape).to(reward.dtype))
        next_tensordict.set(MOVES_KEY, after)
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        tensordict_reset.set(MOVES_KEY, self.moves_to_dirt(batch_rows(tensordict_reset, self.in_keys[1])))
        return tensordict_reset

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        observation_spec[MOVES_KEY] = Unbounded(shape=observation_spec.shape, dtype=torch.float32,
                                                device=observation_spec.device)
        return observation_spec

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError("DirtProgress works inside an env (it shapes the step reward); "
                           "expected use as an env transform, got a call on a stored batch")
