"""Decoupled PPO for asynchronous batches: clip around the learner's policy, weight by its ratio to the actor's.

An async batch was collected by weights one or two updates old (its policy lag). PPO's clip
keeps the new policy near the one that collected the data; with stale data that policy is
already behind, so samples can start outside the clip range. Hilton et al. (2021, "Batch
size-invariance for policy optimization") separate the two roles: the clip is taken around
the *proximal* policy, here the learner's weights as the update starts, and each sample's
objective is weighted by ``pi_prox / pi_behaviour``, which makes the estimate right for the
data at hand; the weight is capped at ``cap`` to bound its variance. TorchRL's
``ClipPPOLoss(delay_actor=True, max_importance_ratio=...)`` is this objective through
functional calls, which cost up to 2x a minibatch here.

Measured on empty5x5 (``benchmarks/training/async_learning.py``, seeds 0-2, lag ~1.5): it
learned *slower* than plain PPO on the same stale batches (median frames to solve 2.1x
single's with cap 100, 3.5x with cap 1, against 1.23x without it), so
``train.lag_correction`` leaves it off by default.
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

#: The cap of the importance weight pi_prox / pi_behaviour (the reference PPO-EWMA code caps at 100; a
#: V-trace-like cap of 1 learned empty5x5 in 1.7x the frames of this cap, benchmarks/LOG.md).
DEFAULT_CAP = 100.0


@torch.no_grad()
def decouple(flat: TensorDictBase, actor: TensorDictModuleBase, *, action_key, log_prob_key, advantage_key,
             cap: float = DEFAULT_CAP) -> dict[str, float]:
    """Rewrite a flat ``[B]`` PPO batch in place for the decoupled objective.

    ``log_prob_key`` becomes the proximal policy's (``actor``'s now) log-probability, so the
    loss clips around it; ``advantage_key`` becomes the batch-normalised advantage times the
    truncated importance weight (the loss must not normalise it again: its minibatch
    normalisation would undo the weights). Returns ``is_weight_mean`` and ``is_capped_share``.
    """
    if isinstance(cap, bool) or not cap > 0:
        raise ValueError(f"cap: expected a number > 0, got {cap!r}")
    proximal = actor.get_dist(flat).log_prob(flat.get(action_key))
    behaviour = flat.get(log_prob_key)
    weight = (proximal - behaviour).exp().clamp(max=cap)
    advantage = flat.get(advantage_key)
    advantage = (advantage - advantage.mean()) / advantage.std().clamp_min(1e-8)
    flat.set(advantage_key, advantage * weight.reshape(advantage.shape))
    flat.set(log_prob_key, proximal.reshape(behaviour.shape))
    return {"is_weight_mean": weight.mean().item(), "is_capped_share": (weight >= cap).float().mean().item()}
