"""``LogitsNetPolicy``: sb3-contrib's masked actor-critic policy with a given network for the logits.

Needs the optional extra ``peers`` (``pip install -e '.[peers]'``). ``MaskablePPO`` with
``"MlpPolicy"`` maps its latent to the logits with one linear layer; this policy puts any
``observation [B, D] -> logits [B, n_actions]`` network there instead (this project's
``MoveScorer``), so the peer trains the very actor this project trains. The critic stays
SB3's (``net_arch["vf"]`` and ``activation_fn``, then a linear value head). The logits go
to ``MaskableCategoricalDistribution`` as they are: it masks them (illegal moves get
``-1e8``) and samples, as TorchRL's ``MaskedCategorical`` does for this project's actor.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sb3_contrib.common.maskable.policies import MaskableActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from torch import nn


class LogitsNetPolicy(MaskableActorCriticPolicy):
    """``MaskableActorCriticPolicy`` whose action head is ``logits_net(obs_dim)``.

    Args:
        *args: ``MaskableActorCriticPolicy``'s (observation space, action space, lr schedule).
        logits_net: builds the logits network from the observation size ``D``; it reads
            the flattened observation itself, so ``net_arch`` must give the actor no layers
            (``dict(pi=[], vf=[...])``).
        **kwargs: ``MaskableActorCriticPolicy``'s other options (``net_arch``,
            ``activation_fn``, ``ortho_init``, ...).

    Raises:
        ValueError: ``net_arch`` gives the actor layers, or the features are not the
            flattened observation.
        TypeError: ``logits_net`` does not build an ``nn.Module``.
    """

    def __init__(self, *args: Any, logits_net: Callable[[int], nn.Module], **kwargs: Any) -> None:
        self._logits_net = logits_net
        super().__init__(*args, **kwargs)

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)
        if not isinstance(self.features_extractor, FlattenExtractor):
            raise ValueError(f"features_extractor_class: expected FlattenExtractor (the logits network reads the "
                             f"observation), got {type(self.features_extractor).__name__}")
        pi = self.net_arch.get("pi", []) if isinstance(self.net_arch, dict) else self.net_arch
        if pi or self.mlp_extractor.latent_dim_pi != self.features_dim:
            raise ValueError(f"net_arch: expected no actor layers (dict(pi=[], vf=[...])), got {self.net_arch!r}")
        net = self._logits_net(self.features_dim)
        if not isinstance(net, nn.Module):
            raise TypeError(f"logits_net: expected a factory of an nn.Module, got one of {type(net).__name__}")
        # Its own initialisation stays (SB3's orthogonal one was given to the linear head it replaces).
        self.action_net = net
        # The optimiser of super()._build holds the replaced head's parameters: rebuild it.
        self.optimizer = self.optimizer_class(self.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)
