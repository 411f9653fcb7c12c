"""``VersionedPolicy``: a collecting policy that stamps each action with its weights' version."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

#: The key of the version stamp in collected transitions.
VERSION_KEY = "policy_version"


class VersionedPolicy(TensorDictModuleBase):
    """Runs ``policy`` and writes ``policy_version`` int64 ``[*batch]`` beside its action.

    The version is a buffer, so it travels with the weights: whatever moves the weights to a
    collector worker (shared memory, a pipe, Ray's object store) moves the version with
    them. It sits in a submodule registered after the policy, so it is written after the
    weights, and it is read before the policy runs: a worker applying new weights between
    two steps (TorchRL's shared-memory receiver does it from a thread) can make a stamp
    older than the weights that acted, never newer. The learner calls :meth:`bump` after
    every update, before the weights are sent; an asynchronous batch's policy lag is the
    learner's version minus its stamps.

    Args:
        policy: the collecting policy (a tensordict module writing the action).
    """

    def __init__(self, policy: TensorDictModuleBase) -> None:
        super().__init__()
        self.policy = policy
        self.in_keys = list(policy.in_keys)
        self.out_keys = [*policy.out_keys, VERSION_KEY]
        self.stamp = _Version()

    @property
    def version(self) -> torch.Tensor:
        return self.stamp.version

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        stamp = self.stamp.version.expand(tensordict.batch_size).clone()
        return self.policy(tensordict).set(VERSION_KEY, stamp)

    @torch.no_grad()
    def bump(self) -> int:
        """One update more: the version after it."""
        self.stamp.version.add_(1)
        return int(self.stamp.version)


class _Version(torch.nn.Module):
    """The version buffer, in a module of its own (see :class:`VersionedPolicy`)."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("version", torch.zeros((), dtype=torch.int64))
