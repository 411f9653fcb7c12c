"""``KLAnchor``: a penalty that keeps a learning policy near a frozen copy of itself."""

from __future__ import annotations

import copy

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from components.training.fast_policy import CategoricalSampler


class KLAnchor:
    """``coeff * KL(policy || anchor)`` on a minibatch, the anchor a frozen copy of the actor's network.

    PPO's clipped objective only keeps each update near the policy that collected the batch;
    over many updates the policy drifts as far as the advantages lead it. After behaviour
    cloning that drift was measured to trade the clone's short paths for fewer turns. The
    anchor (the network as it was when the actor started learning: the clone) bounds the
    drift: the policy moves from the clone only where the advantage pays for the divergence.
    The KL is exact over the 8 moves (masked moves carry probability 0 under both).

    Args:
        actor: the ``ProbabilisticActor`` that learns.
        sampler: its :class:`~components.training.fast_policy.CategoricalSampler` (its network
            and mask key are read); with ``coeff`` > 0 a categorical actor is required.
        coeff: the penalty's weight; 0 turns it off.
    """

    def __init__(self, actor: TensorDictModuleBase, sampler: TensorDictModuleBase, coeff: float) -> None:
        self.coeff = float(coeff)
        if self.coeff > 0 and not isinstance(sampler, CategoricalSampler):
            raise ValueError(f"ppo.anchor_coeff: expected a categorical actor (ProbabilisticActor over logits), "
                             f"got {type(actor).__name__}")
        self._sampler = sampler
        #: The frozen network, from :meth:`take` on (None before, or with ``coeff`` 0).
        self.network: nn.Module | None = None

    @property
    def active(self) -> bool:
        return self.network is not None

    def take(self) -> None:
        """Freeze a copy of the actor's network now, unless one was taken (or the penalty is off)."""
        if self.coeff > 0 and self.network is None:
            self.network = copy.deepcopy(self._sampler.net.module).requires_grad_(False)

    def load_state_dict(self, state: dict) -> None:
        """Restore a saved anchor (a resumed run keeps the anchor it started from)."""
        self.take()  # a frozen network of the right shape, then the saved weights in it
        if self.network is not None:
            self.network.load_state_dict(state)

    def loss(self, batch: TensorDictBase) -> torch.Tensor:
        """``coeff`` times the mean over ``batch`` of ``KL(policy || anchor)``."""
        if self.network is None:
            raise RuntimeError("KLAnchor.loss: expected take() first, got no anchor")
        inputs = [batch.get(k) for k in self._sampler.net.in_keys]
        logits = self._sampler.net.module(*inputs)
        with torch.no_grad():
            anchor = self.network(*inputs)
        allowed = batch.get(self._sampler.mask_key) if self._sampler.mask_key is not None else None
        if allowed is not None:
            logits = logits.masked_fill(~allowed, float("-inf"))
            anchor = anchor.masked_fill(~allowed, float("-inf"))
        log_p, log_q = torch.log_softmax(logits, -1), torch.log_softmax(anchor, -1)
        if allowed is None:
            return self.coeff * (log_p.exp() * (log_p - log_q)).sum(-1).mean()
        # Masked moves carry probability 0 under both; their -inf must not reach the product,
        # whose gradient would be 0 * inf = NaN even where torch.where does not select it.
        log_p, log_q = log_p.masked_fill(~allowed, 0.0), log_q.masked_fill(~allowed, 0.0)
        terms = log_p.exp() * (log_p - log_q) * allowed
        return self.coeff * terms.sum(-1).mean()
