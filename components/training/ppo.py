"""PPO (the paper's choice) from TorchRL parts: ``ClipPPOLoss``, ``GAE``, tensordict modules."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.data import Categorical, TensorSpec
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from components.training.collectors.lag_correction import decouple
from components.training.fast_policy import sampler_for
from components.training.kl_anchor import KLAnchor
from components.training.networks import ExportedPolicy, make_actor, make_critic
from components.training.ppo_batch import gae_keys, loss_keys, minibatches, write_values

#: ClipPPOLoss outputs logged (as ``losses/<name>``).
_LOGGED = {"loss_objective": "objective", "loss_critic": "critic", "loss_entropy": "entropy_bonus",
           "entropy": "entropy", "kl_approx": "kl_approx", "clip_fraction": "clip_fraction",
           "loss_anchor": "anchor"}


#: Time steps from which GAE runs vectorised rather than as a loop over time.
VECTORIZED_GAE_FROM = 64


@dataclass
class PPOConfig:
    """PPO hyper-parameters (defaults measured to solve empty5x5 in seconds on 2 cores).

    Args:
        frames_per_batch: frames collected per iteration (all envs together).
        minibatch_size: samples per gradient step; large minibatches keep the CPU busy in
            few, big matrix products, which is what makes the update fast here.
        epochs: passes over each batch.
        lr: Adam learning rate.
        gamma, lmbda: discount and GAE lambda.
        clip_epsilon: PPO ratio clip.
        entropy_coeff, critic_coeff: loss weights.
        max_grad_norm: gradient clipping.
        hidden: hidden layer sizes of actor and critic.
        activation: ``"tanh"``, ``"relu"`` or ``"elu"``.
        critic_warmup: frames at the start during which only the critic learns: a policy
            warm-started by behaviour cloning then meets value estimates that fit it, instead
            of a random critic's noisy advantages.
        anchor_coeff: weight of ``KL(policy || anchor)`` in the actor's loss, where the anchor
            is a frozen copy of the actor taken when it starts learning (after the warm-up:
            the behaviour clone in the learned cleaner's recipe); 0 leaves PPO as it is.
        networks: a factory of other networks (``actor(obs_dim, action_spec)``,
            ``critic(obs_dim)``, ``spec()``; e.g. ``move_scorer.ScorerNetworks``); None: the
            MLPs of ``hidden`` and ``activation``.
    """

    frames_per_batch: int = 8192
    minibatch_size: int = 4096
    epochs: int = 2
    lr: float = 3e-3
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.01
    critic_coeff: float = 0.5
    max_grad_norm: float = 1.0
    hidden: Sequence[int] = field(default_factory=lambda: (64, 64))
    activation: str = "relu"
    critic_warmup: int = 0
    anchor_coeff: float = 0.0
    networks: Any = None

    def __post_init__(self) -> None:
        for name in ("frames_per_batch", "minibatch_size", "epochs"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"ppo.{name}: expected a positive integer, got {value!r}")
        if not 0.0 < self.lr < 1.0:
            raise ValueError(f"ppo.lr: expected a value in (0, 1), got {self.lr!r}")
        if not (0.0 <= self.gamma <= 1.0 and 0.0 <= self.lmbda <= 1.0):
            raise ValueError(f"ppo.gamma/lmbda: expected values in [0, 1], got {self.gamma!r}, {self.lmbda!r}")
        if isinstance(self.anchor_coeff, bool) or not isinstance(self.anchor_coeff, (int, float)) \
                or not self.anchor_coeff >= 0:
            raise ValueError(f"ppo.anchor_coeff: expected a number >= 0, got {self.anchor_coeff!r}")
        self.hidden = tuple(int(h) for h in self.hidden)


class PPOTrainer:
    """Clipped PPO on a batched env; episodes outside the elite set are left out of updates.

    Args:
        obs_dim: size of the ``"observation"`` vector.
        action_spec: the env's action spec (8 headings).
        config: hyper-parameters.
        device: where the networks live.
    """

    algo = "ppo"

    def __init__(self, obs_dim: int, action_spec: TensorSpec, config: PPOConfig,
                 device: torch.device | str = "cpu") -> None:
        self.config = config
        self.obs_dim = obs_dim
        n_actions = int(action_spec.space.n)
        # Per-sample spec: the networks then serve any batch size (training and evaluation).
        action_spec = Categorical(n_actions, shape=(), dtype=torch.int64)
        if config.networks is None:
            self.actor = make_actor(obs_dim, n_actions, config.hidden, action_spec, config.activation).to(device)
            self.critic = make_critic(obs_dim, config.hidden, config.activation).to(device)
        else:
            self.actor = config.networks.actor(obs_dim, action_spec).to(device)
            self.critic = config.networks.critic(obs_dim).to(device)
        # functional=False: the loss calls the networks as they are instead of swapping
        # their parameters in at every call (TorchRL's option; up to 2x per minibatch here).
        # No explained variance: nothing logs it, and it costs two variances a minibatch.
        self.loss = ClipPPOLoss(self.actor, self.critic, clip_epsilon=config.clip_epsilon,
                                entropy_coeff=config.entropy_coeff, critic_coeff=config.critic_coeff,
                                normalize_advantage=True, functional=False, log_explained_variance=False)
        # No value network: ``write_values`` gives GAE the values in one critic pass.
        self.gae = GAE(gamma=config.gamma, lmbda=config.lmbda, value_network=None, average_gae=False)
        # foreach: one C++ loop over the parameter tensors instead of a Python one (the same arithmetic,
        # bit for bit; fused=True is faster still but rounds differently).
        self.optim = torch.optim.Adam(self.loss.parameters(), lr=config.lr, foreach=True)
        self._actor_learns = config.critic_warmup <= 0
        self._sampler = sampler_for(self.actor)
        self.anchor = KLAnchor(self.actor, self._sampler, config.anchor_coeff)
        self._gae_keys = gae_keys(self.critic, self.loss)
        self._loss_keys = loss_keys(self.loss)
        #: Decoupled PPO for batches of older weights (``collectors.lag_correction``): set for
        #: asynchronous collection; False keeps PPO's own objective (and its data, bit for bit).
        self.decoupled = False

    @property
    def frames_per_batch(self) -> int:
        return self.config.frames_per_batch

    @property
    def learn_keys(self) -> list:
        """The keys of a collected batch that ``update`` reads (the loop drops the rest)."""
        return list(self._gae_keys)

    @property
    def collect_policy(self) -> nn.Module:
        """What the Collector runs: the actor's network with a lean categorical sampler."""
        return self._sampler

    @property
    def policy(self) -> nn.Module:
        """The actor; act greedily under ``set_exploration_type(DETERMINISTIC)``."""
        return self.actor

    @property
    def network(self) -> nn.Module:
        """The plain network ``observation [B, D] -> logits [B, 8]`` (logged to MLflow)."""
        return ExportedPolicy(self.actor[0].module)

    def step_schedules(self, frames: int) -> None:
        """The actor learns once ``critic_warmup`` frames have passed (the anchor is taken then)."""
        self._actor_learns = frames >= self.config.critic_warmup
        if self._actor_learns:
            self.anchor.take()

    @torch.no_grad()
    def advantage(self, batch: TensorDictBase) -> TensorDictBase:
        """Write values, ``"advantage"`` and ``"value_target"`` (GAE) into a ``[..., T]`` batch."""
        # TorchRL's loop over time is the faster GAE for a collector's [N, 16]; the ES hold hands
        # over whole episodes as one [1, L] sequence, where the loop ran L steps (57% of
        # training time at L ~ 8k) and the vectorised form takes one pass (measured ~10x).
        self.gae.vectorized = batch.shape[-1] > VECTORIZED_GAE_FROM
        return self.gae(write_values(batch, self.critic))

    def update(self, batch: TensorDictBase, keep: torch.Tensor | None = None) -> dict[str, float]:
        """One PPO update on a time-contiguous ``[..., T]`` batch; ``keep`` ``[..., T]`` selects
        the transitions to learn from (GAE still runs over the whole batch)."""
        if keep is not None and not keep.any():
            return {}
        data = self.advantage(batch.select(*self._gae_keys, strict=False))
        flat = data.select(*self._loss_keys).reshape(-1)
        if keep is not None:
            flat = flat[keep.reshape(-1)]
        extra = {}
        if self.decoupled:
            keys = self.loss.tensor_keys
            extra = decouple(flat, self.actor, action_key=keys.action, log_prob_key=keys.sample_log_prob,
                             advantage_key=keys.advantage)
        self.loss.normalize_advantage = not self.decoupled
        size = flat.numel()
        mb = min(self.config.minibatch_size, size)
        logged: list[torch.Tensor] = []
        names: list[str] = []
        params = list(self.loss.parameters())
        for minibatch in minibatches(flat, mb, self.config.epochs):
            out = self.loss(minibatch)
            total = out["loss_critic"]
            if self._actor_learns:
                total = total + out["loss_objective"] + out["loss_entropy"]
                if self.anchor.active:
                    out["loss_anchor"] = self.anchor.loss(minibatch)
                    total = total + out["loss_anchor"]
            self.optim.zero_grad(set_to_none=True)
            total.backward()
            nn.utils.clip_grad_norm_(params, self.config.max_grad_norm)
            self.optim.step()
            names = [k for k in _LOGGED if k in out.keys()]
            logged.append(torch.stack([out[k].detach().float().reshape(()) for k in names]))
        # One conversion at the end: a float() per loss term and minibatch cost more than the term.
        means = torch.stack(logged).mean(0).tolist()
        return {**{_LOGGED[k]: v for k, v in zip(names, means)}, **extra}

    def state_dict(self) -> dict:
        state = {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                 "optim": self.optim.state_dict()}
        if self.anchor.network is not None:
            state["anchor"] = self.anchor.network.state_dict()
        return state

    def load_state_dict(self, state: dict, weights_only: bool = False) -> None:
        """Load networks (and, unless ``weights_only``, the optimiser) from ``state``."""
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        if not weights_only and "optim" in state:
            self.optim.load_state_dict(state["optim"])
        if "anchor" in state:
            self.anchor.load_state_dict(state["anchor"])

    def policy_spec(self) -> dict:
        """What it takes to rebuild the acting network from a checkpoint."""
        if self.config.networks is not None:
            return {**self.config.networks.spec(), "obs_dim": self.obs_dim, "n_actions": 8}
        return {"kind": "actor", "obs_dim": self.obs_dim, "hidden": list(self.config.hidden),
                "activation": self.config.activation, "n_actions": 8}
