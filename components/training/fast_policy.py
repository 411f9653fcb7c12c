"""``CategoricalSampler``: the collect-time twin of a categorical ``ProbabilisticActor``.

At every env step the Collector calls the policy on the whole batch. TorchRL's
``ProbabilisticActor`` builds a distribution object, validates its arguments and the
sample, and moves data through a few nested tensordict modules; for a 512-row batch that
plumbing cost more than the network (about 2 ms of a Categorical's sample against 0.2 ms
here, measured at 512 rows). The sampler runs the actor's own network and draws from the
same categorical distribution by the Gumbel-max rule (``argmax(log p - log E)``,
``E ~ Exp(1)``: an exact sample), writing the same keys: ``"logits"``,
``"action"``, ``"action_log_prob"``. Under ``ExplorationType.DETERMINISTIC`` it takes the
argmax. An action mask (``mask_key``) sets the logits of masked actions to ``-inf``, as
TorchRL's ``MaskedCategorical`` does. Learning still goes through the actor itself
(``ClipPPOLoss``), so nothing about the update changes.
"""

from __future__ import annotations

from collections.abc import Callable

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase
from tensordict.utils import NestedKey
from torch import nn
from torch.nn import functional as F
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import MLP


def _hooked(module: nn.Module) -> bool:
    return bool(module._forward_hooks or module._forward_pre_hooks or nn.modules.module._global_forward_hooks
                or nn.modules.module._global_forward_pre_hooks)


def lean_forward(module: nn.Module) -> Callable[..., torch.Tensor]:
    """``module``'s forward with ``nn.Module.__call__``'s overhead left out along plain chains.

    An ``nn.Sequential`` (or TorchRL's ``MLP`` with an integer output size) of ``nn.Linear``
    and ``nn.ReLU`` layers becomes the same ``F.linear`` and ``torch.relu`` calls their
    ``forward`` makes (a 3-layer MLP on one row: about 40% of its time was the calls'
    overhead); any other module, one with hooks or one compiled in place
    (``nn.Module.compile``), is called as it is.
    """
    if _hooked(module) or getattr(module, "_compiled_call_impl", None) is not None:
        return module
    if type(module) in (nn.Sequential, MLP) and not getattr(module, "_reshape_out", False):
        layers, concat = [lean_forward(m) for m in module], type(module) is MLP

        def chain(*x: torch.Tensor) -> torch.Tensor:
            out = torch.cat([*x], -1) if concat and len(x) > 1 else x[0]  # as MLP joins several inputs
            for layer in layers:
                out = layer(out)
            return out
        return chain
    if type(module) is nn.Linear:
        params = module._parameters  # read at every call: the optimiser updates them in place
        return lambda x: F.linear(x, params["weight"], params["bias"])
    if type(module) is nn.ReLU and not module.inplace:
        return torch.relu
    return module


class CategoricalSampler(TensorDictModuleBase):
    """Sample ``action`` from ``Categorical(logits=net(obs))`` with few tensordict operations.

    Args:
        net: the actor's ``TensorDictModule`` from observation keys to one logits key.
        action_key, log_prob_key: where the action and its log-probability go.
        mask_key: a bool ``[..., n_actions]`` key of allowed actions (None: all allowed).
    """

    def __init__(self, net: TensorDictModule, *, action_key: NestedKey = "action",
                 log_prob_key: NestedKey = "action_log_prob", mask_key: NestedKey | None = None) -> None:
        super().__init__()
        if len(net.out_keys) != 1:
            raise ValueError(f"net: expected a module with one logits out_key, got {net.out_keys}")
        self.net = net
        # The network's own layer calls without nn.Module's per-call overhead (15% of a
        # 512-row draw); hooks added to the network after this are not seen.
        self._logits = lean_forward(net.module)
        self.mask_key = mask_key
        self.in_keys = list(net.in_keys) + ([mask_key] if mask_key is not None else [])
        self.out_keys = [net.out_keys[0], action_key, log_prob_key]

    def __getstate__(self) -> dict:
        # The lean forward is a closure over the layers (a lambda pickle refuses): a collector
        # worker receives this module pickled and rebuilds it over its own copy of the layers.
        state = dict(super().__getstate__())
        state.pop("_logits", None)
        return state

    def __setstate__(self, state: dict) -> None:
        super().__setstate__(state)
        self._logits = lean_forward(self.net.module)

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        logits = self._logits(*(tensordict.get(k) for k in self.net.in_keys))
        if self.mask_key is not None:
            logits = logits.masked_fill(~tensordict.get(self.mask_key), float("-inf"))
        log_p = torch.log_softmax(logits, dim=-1)
        if exploration_type() in (ExplorationType.DETERMINISTIC, ExplorationType.MODE):
            action = log_p.argmax(-1)
        else:  # Gumbel-max; the clamp keeps log(E) finite, so masked actions stay at -inf
            noise = torch.empty_like(log_p).exponential_().clamp_(min=1e-30).log_()
            action = (log_p - noise).argmax(-1)
        logits_key, action_key, log_prob_key = self.out_keys
        tensordict.set(logits_key, logits)
        tensordict.set(action_key, action)
        tensordict.set(log_prob_key, log_p.gather(-1, action.unsqueeze(-1)).squeeze(-1))
        return tensordict


def sampler_for(actor: TensorDictModuleBase) -> TensorDictModuleBase:
    """A ``CategoricalSampler`` over ``actor``'s network when ``actor`` is a ``ProbabilisticActor``
    of ``torch.distributions.Categorical`` (or TorchRL's ``MaskedCategorical``, whose mask key
    it reads), else ``actor`` itself."""
    from torch.distributions import Categorical
    from torchrl.modules import MaskedCategorical, ProbabilisticActor

    if not isinstance(actor, ProbabilisticActor) or not isinstance(actor.module[0], TensorDictModule):
        return actor
    net, prob = actor.module[0], actor.module[-1]
    names = list(getattr(prob, "dist_keys", prob.in_keys))
    source = dict(zip(names, prob.in_keys))
    if source.get("logits") != net.out_keys[0] or len(prob.out_keys) < 2:
        return actor
    keys = {"action_key": prob.out_keys[0], "log_prob_key": prob.out_keys[1]}
    if prob.distribution_class is Categorical and names == ["logits"]:
        return CategoricalSampler(net, **keys)
    if prob.distribution_class is MaskedCategorical and sorted(names) == ["logits", "mask"]:
        return CategoricalSampler(net, mask_key=source["mask"], **keys)
    return actor
