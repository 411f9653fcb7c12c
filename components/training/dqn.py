"""DQN and Dueling DQN (the paper's Fig. 5) from TorchRL parts: ``DQNLoss``, a replay buffer,
epsilon-greedy exploration and target-network updates."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictSequential
from torch import nn
from torchrl.data import Categorical, LazyTensorStorage, ReplayBuffer, TensorSpec
from torchrl.data.replay_buffers.samplers import RandomSampler
from torchrl.modules import EGreedyModule
from torchrl.objectives import DQNLoss, SoftUpdate

from components.training.networks import ExportedPolicy, make_qnet


@dataclass
class DQNConfig:
    """DQN hyper-parameters.

    Args:
        frames_per_batch: frames collected per iteration (all envs together).
        buffer_size: replay capacity in transitions.
        batch_size: samples per gradient step.
        updates_per_batch: gradient steps per iteration.
        lr: Adam learning rate.
        gamma: discount.
        eps_start, eps_end, eps_frames: epsilon-greedy schedule (linear over frames).
        tau: soft target-network update rate per gradient step.
        double_dqn: use the online network to pick the target action.
        dueling: dueling value/advantage head.
        hidden: hidden layer sizes; activation: ``"relu"``, ``"tanh"`` or ``"elu"``.
        warmup_frames: frames collected before the first update.
    """

    frames_per_batch: int = 2048
    buffer_size: int = 200_000
    batch_size: int = 1024
    updates_per_batch: int = 8
    lr: float = 1e-3
    gamma: float = 0.99
    eps_start: float = 1.0
    eps_end: float = 0.05
    eps_frames: int = 150_000
    tau: float = 0.02
    double_dqn: bool = True
    dueling: bool = False
    hidden: Sequence[int] = field(default_factory=lambda: (64, 64))
    activation: str = "relu"
    warmup_frames: int = 8192

    def __post_init__(self) -> None:
        for name in ("frames_per_batch", "buffer_size", "batch_size", "updates_per_batch", "eps_frames"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"dqn.{name}: expected a positive integer, got {value!r}")
        if not 0.0 <= self.eps_end <= self.eps_start <= 1.0:
            raise ValueError(f"dqn.eps_start/eps_end: expected 0 <= end <= start <= 1, "
                             f"got {self.eps_start!r}, {self.eps_end!r}")
        if not 0.0 < self.tau <= 1.0:
            raise ValueError(f"dqn.tau: expected a value in (0, 1], got {self.tau!r}")
        self.hidden = tuple(int(h) for h in self.hidden)


class DQNTrainer:
    """(Double, optionally dueling) DQN; episodes outside the elite set never enter the buffer.

    Args:
        obs_dim: size of the ``"observation"`` vector.
        action_spec: the env's action spec.
        config: hyper-parameters.
        device: where the networks live.
    """

    def __init__(self, obs_dim: int, action_spec: TensorSpec, config: DQNConfig,
                 device: torch.device | str = "cpu") -> None:
        self.config = config
        self.obs_dim = obs_dim
        self.algo = "dueling_dqn" if config.dueling else "dqn"
        n_actions = int(action_spec.space.n)
        # Per-sample spec: the networks then serve any batch size (training and evaluation).
        action_spec = Categorical(n_actions, shape=(), dtype=torch.int64)
        self.qnet = make_qnet(obs_dim, n_actions, config.hidden, action_spec, config.dueling,
                              config.activation).to(device)
        self.explore = EGreedyModule(action_spec, eps_init=float(config.eps_start), eps_end=float(config.eps_end),
                                     annealing_num_steps=config.eps_frames)
        self._collect = TensorDictSequential(self.qnet, self.explore)
        self.loss = DQNLoss(self.qnet, delay_value=True, double_dqn=config.double_dqn,
                            action_space=action_spec, loss_function="smooth_l1")
        self.loss.make_value_estimator(gamma=config.gamma)
        self.target = SoftUpdate(self.loss, tau=config.tau)
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=config.lr)
        self.buffer = ReplayBuffer(storage=LazyTensorStorage(config.buffer_size, device=device),
                                   sampler=RandomSampler(), batch_size=config.batch_size)
        self._seen = 0

    @property
    def frames_per_batch(self) -> int:
        return self.config.frames_per_batch

    @property
    def collect_policy(self) -> nn.Module:
        return self._collect

    @property
    def policy(self) -> nn.Module:
        """The greedy Q-value actor."""
        return self.qnet

    @property
    def network(self) -> nn.Module:
        """The plain network ``observation [B, D] -> Q-values [B, 8]`` (logged to MLflow)."""
        return ExportedPolicy(self.qnet[0].module)

    def step_schedules(self, frames: int) -> None:
        """Anneal epsilon to where it should be after ``frames`` frames."""
        c = self.config
        frac = min(1.0, frames / c.eps_frames)
        self.explore.eps.fill_(c.eps_start + frac * (c.eps_end - c.eps_start))

    def update(self, batch: TensorDictBase, keep: torch.Tensor | None = None) -> dict[str, float]:
        """Store the kept transitions of a ``[N, T]`` batch, then take gradient steps."""
        flat = batch.reshape(-1)
        if keep is not None:
            flat = flat[keep.reshape(-1)] if keep.any() else flat[:0]
        flat = flat.select("observation", "action", ("next", "observation"), ("next", "reward"),
                           ("next", "done"), ("next", "terminated"))
        if flat.numel():
            self.buffer.extend(flat)
        self._seen += batch.numel()
        if self._seen < self.config.warmup_frames or len(self.buffer) < self.config.batch_size:
            return {"epsilon": float(self.explore.eps)}
        total = 0.0
        for _ in range(self.config.updates_per_batch):
            out = self.loss(self.buffer.sample())
            self.optim.zero_grad(set_to_none=True)
            out["loss"].backward()
            nn.utils.clip_grad_norm_(self.loss.parameters(), 10.0)
            self.optim.step()
            self.target.step()
            total += float(out["loss"].detach())
        return {"td": total / self.config.updates_per_batch, "epsilon": float(self.explore.eps)}

    def state_dict(self) -> dict:
        return {"qnet": self.qnet.state_dict(), "loss": self.loss.state_dict(), "optim": self.optim.state_dict(),
                "seen": self._seen}

    def load_state_dict(self, state: dict, weights_only: bool = False) -> None:
        """Load the networks (and, unless ``weights_only``, optimiser and counters)."""
        self.qnet.load_state_dict(state["qnet"])
        if not weights_only:
            self.loss.load_state_dict(state["loss"])
            self.optim.load_state_dict(state["optim"])
            self._seen = int(state.get("seen", 0))

    def policy_spec(self) -> dict:
        return {"kind": "qnet", "obs_dim": self.obs_dim, "hidden": list(self.config.hidden),
                "activation": self.config.activation, "n_actions": 8, "dueling": self.config.dueling}
