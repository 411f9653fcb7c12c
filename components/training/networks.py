"""The networks every algorithm uses: MLP actor, critic and (dueling) Q-network."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torch.distributions import Categorical
from torchrl.data import TensorSpec
from torchrl.modules import MLP, ProbabilisticActor, QValueActor, ValueOperator

ACTIVATIONS = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU}


def _activation(name: str) -> type[nn.Module]:
    if name not in ACTIVATIONS:
        raise ValueError(f"activation: expected one of {sorted(ACTIVATIONS)}, got {name!r}")
    return ACTIVATIONS[name]


def mlp(in_dim: int, out_dim: int, hidden: Sequence[int], activation: str = "tanh") -> MLP:
    """A plain MLP ``in_dim -> hidden... -> out_dim``."""
    if in_dim < 1 or out_dim < 1 or any(h < 1 for h in hidden):
        raise ValueError(f"expected positive layer sizes, got in={in_dim}, hidden={list(hidden)}, out={out_dim}")
    return MLP(in_features=in_dim, out_features=out_dim, num_cells=list(hidden),
               activation_class=_activation(activation))


def make_actor(in_dim: int, n_actions: int, hidden: Sequence[int], action_spec: TensorSpec | None = None,
               activation: str = "tanh", obs_key: str = "observation") -> ProbabilisticActor:
    """A categorical policy reading ``obs_key`` and writing ``"logits"``, ``"action"``, its log-prob."""
    net = TensorDictModule(mlp(in_dim, n_actions, hidden, activation), in_keys=[obs_key], out_keys=["logits"])
    return ProbabilisticActor(net, in_keys=["logits"], distribution_class=Categorical,
                              return_log_prob=True, spec=action_spec)


def make_critic(in_dim: int, hidden: Sequence[int], activation: str = "tanh",
                obs_key: str = "observation") -> ValueOperator:
    """A state-value network reading ``obs_key`` and writing ``"state_value"``."""
    return ValueOperator(mlp(in_dim, 1, hidden, activation), in_keys=[obs_key])


class DuelingHead(nn.Module):
    """Dueling Q-values (Wang et al. 2016): ``Q = V + A - mean(A)`` over a shared MLP trunk."""

    def __init__(self, in_dim: int, n_actions: int, hidden: Sequence[int], activation: str = "relu") -> None:
        super().__init__()
        if not hidden:
            raise ValueError("hidden: expected at least one hidden layer for a dueling network, got []")
        *trunk, last = list(hidden)
        self.trunk = nn.Sequential(mlp(in_dim, last, trunk, activation), _activation(activation)())
        self.value = nn.Linear(last, 1)
        self.advantage = nn.Linear(last, n_actions)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        z = self.trunk(x)
        adv = self.advantage(z)
        return self.value(z) + adv - adv.mean(-1, keepdim=True)


def make_qnet(in_dim: int, n_actions: int, hidden: Sequence[int], action_spec: TensorSpec,
              dueling: bool = False, activation: str = "relu", obs_key: str = "observation") -> QValueActor:
    """A Q-value actor (greedy over ``"action_value"``), plain or dueling."""
    net = DuelingHead(in_dim, n_actions, hidden, activation) if dueling else mlp(in_dim, n_actions, hidden, activation)
    return QValueActor(net, in_keys=[obs_key], spec=action_spec)


class ExportedPolicy(nn.Module):
    """``observation [B, D] -> scores [B, 8]`` (logits or Q-values) with a one-tensor
    ``forward``, which is what ``torch.export`` (MLflow's model format) traces."""

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = net

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return self.net(observation)
