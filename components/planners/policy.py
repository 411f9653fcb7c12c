"""A trained policy as a planner: the checkpoint's actor, acting greedily through the same runner.

A learned policy reads ``"observation"``, which the variant's transforms build from the
env's state; so :class:`PolicyPlanner` also says how to wrap the evaluation env
(:meth:`PolicyPlanner.wrap_env`: a ``TransformedEnv`` with the variant's observation
transforms, which pass the env's report keys through untouched). The runner calls it
and then plays the episodes exactly as for every other planner.

Checkpoints are the training task's (``components.training.run_state.checkpoint``, format
``cleaning-robot-checkpoint/1``, loaded with ``weights_only=True``): ``"policy_spec"``
(``kind`` ``"actor"`` or ``"qnet"``, ``obs_dim``, ``hidden``, ``activation``, ``n_actions``,
``dueling``), ``"trainer"`` (``"actor"`` or ``"qnet"`` weights) and ``"variant"`` (the
resolved variant config, whose ``transforms`` are ``_target_`` entries; only
``components.transforms.*`` targets are instantiated).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn
from torchrl.data import Categorical
from torchrl.envs import EnvBase, Transform, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from components.env.constants import N_HEADINGS
from components.planners.base import PlannerContext
from components.training.fast_policy import CategoricalSampler, sampler_for

#: Only transforms of this package are built from a checkpoint's variant config.
TRANSFORM_PREFIX = "components.transforms."
#: Transforms a variant may list that only shape training (spec masking): skipped when acting.
TRAINING_ONLY = ("torchrl.envs.ActionMask", "torchrl.envs.transforms.ActionMask")


def observation_transforms(variant: Mapping[str, Any]) -> list[Transform]:
    """The observation transforms of a variant config (shaping and elite marking left out).

    Raises:
        ValueError: no ``transforms`` list, a target outside ``components.transforms``, or
            no observation transform.
    """
    from hydra.utils import instantiate

    entries = variant.get("transforms") if isinstance(variant, Mapping) else None
    if not isinstance(entries, Sequence) or isinstance(entries, str):
        raise ValueError(f"checkpoint variant: expected a 'transforms' list, got {entries!r}")
    out = []
    for entry in entries:
        target = entry.get("_target_", "") if isinstance(entry, Mapping) else ""
        if target in TRAINING_ONLY:
            continue
        if not isinstance(target, str) or not target.startswith(TRANSFORM_PREFIX):
            raise ValueError(f"checkpoint variant: expected transforms under {TRANSFORM_PREFIX}*, got {target!r}")
        transform = instantiate(dict(entry))
        if getattr(transform, "policy_keys", None) or getattr(transform, "acting_keys", None):
            out.append(transform)
    if not out:
        raise ValueError("checkpoint variant: expected at least one observation transform, got none")
    return out


def build_network(spec: Mapping[str, Any], trainer_state: Mapping[str, Any]) -> nn.Module:
    """The acting network of ``spec`` (a checkpoint's ``policy_spec``) with its weights.

    Raises:
        ValueError: an unknown ``kind`` or weights that do not fit.
    """
    from components.training.networks import make_actor, make_qnet

    kind, obs_dim, hidden = spec.get("kind"), int(spec["obs_dim"]), list(spec["hidden"])
    action_spec = Categorical(N_HEADINGS, shape=torch.Size([]), dtype=torch.int64)
    if kind == "actor":
        net, key = make_actor(obs_dim, N_HEADINGS, hidden, action_spec, spec.get("activation", "tanh")), "actor"
    elif kind == "move_scorer":
        from components.training.move_scorer import ScorerNetworks

        net, key = ScorerNetworks.actor_from_spec(spec, action_spec), "actor"
    elif kind == "qnet":
        net = make_qnet(obs_dim, N_HEADINGS, hidden, action_spec, bool(spec.get("dueling", False)),
                        spec.get("activation", "relu"))
        key = "qnet"
    else:
        raise ValueError(f"checkpoint policy_spec: expected kind 'actor', 'move_scorer' or 'qnet', got {kind!r}")
    try:
        net.load_state_dict(trainer_state[key])
    except (KeyError, RuntimeError) as err:
        raise ValueError(f"checkpoint: the {key!r} weights do not fit its policy_spec ({err})") from err
    return net.eval()


#: How a policy acts: its most likely action, or a draw from its action distribution.
MODES = ("greedy", "sample")


class PolicyPlanner(TensorDictModuleBase):
    """A policy network with the observation transforms it was trained on.

    ``mode="greedy"`` takes the argmax; ``mode="sample"`` draws from the policy's action
    distribution (seeded by the global torch seed). A reactive policy that sees only its
    neighbourhood can fall into a loop when greedy; sampling walks out of it. Measured on
    living20 zero-shot after 300k frames on empty5x5: greedy stalled at 10-48% coverage,
    sampling cleaned the whole room in 92% of episodes. Q-networks are always greedy.

    Args:
        net: reads ``obs_key`` (and whatever else), writes ``"action"`` (an index or one-hot).
        make_transforms: builds a fresh list of observation transforms for an env (None:
            the net reads the env's own keys).
        obs_key: the key the transforms' ``CatTensors`` writes.
        mode: ``"greedy"`` or ``"sample"``.
    """

    in_keys = ["observation"]
    out_keys = ["action"]

    def __init__(self, net: nn.Module, make_transforms: Callable[[], list[Transform]] | None = None,
                 obs_key: str = "observation", mode: str = "greedy", obs_dim: int | None = None) -> None:
        super().__init__()
        #: The width of ``obs_key`` the network was trained on (None: not known).
        self.obs_dim = obs_dim
        if mode not in MODES:
            raise ValueError(f"policy mode: expected one of {list(MODES)}, got {mode!r}")
        self.net = net
        self.make_transforms = make_transforms
        self.obs_key = obs_key
        self.mode = mode
        # The runner repeats one episode K times for deterministic planners.
        self.deterministic = mode == "greedy"
        # Greedy acting through the actor's logits (the collector's sampler, in argmax mode):
        # building MaskedCategorical and its log-prob was a fifth of a 4096-row step.
        fast = sampler_for(net) if mode == "greedy" else None
        self._greedy = fast if isinstance(fast, CategoricalSampler) else None

    def wrap_env(self, env: EnvBase) -> EnvBase:
        """``env`` with the observation transforms (``CatTensors`` into ``obs_key`` last)."""
        if self.make_transforms is None:
            return env
        wrapped = self._wrap(env)
        width = int(wrapped.observation_spec[self.obs_key].shape[-1])
        if self.obs_dim is not None and width != self.obs_dim:
            raise ValueError(f"policy: expected an env whose {self.obs_key!r} has the {self.obs_dim} values it was "
                             f"trained on, got {width}: a policy trained with the full map cannot read a range "
                             f"sensor's known map, nor one trained with a sensor the full map (env.sensor)")
        return wrapped

    def _wrap(self, env: EnvBase) -> EnvBase:
        from components.transforms.compose import make_transforms

        return TransformedEnv(env, make_transforms(self.make_transforms(), observation_key=self.obs_key))

    def fits(self, env: EnvBase) -> bool:
        """Whether the observation its transforms build on ``env`` has the width it was trained on.

        A policy trained with the full map cannot read a sensor's known map (the cleaner's coarse
        maps gain an unknown channel), nor one trained with a sensor the full map.
        """
        if self.obs_dim is None or self.make_transforms is None:
            return True
        return int(self._wrap(env).observation_spec[self.obs_key].shape[-1]) == self.obs_dim

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if self._greedy is not None:
            with set_exploration_type(ExplorationType.DETERMINISTIC):
                action = self._greedy(tensordict).get("action")
            tensordict.set("action", action.reshape(tensordict.batch_size))
            return tensordict
        if self.mode == "sample":
            with set_exploration_type(ExplorationType.RANDOM):
                out = self.net(tensordict)
        else:
            out = self.net(tensordict)
        action = out.get("action")
        if action.shape[-1:] == (N_HEADINGS,) and action.dim() == tensordict.batch_dims + 1:
            action = action.argmax(-1)  # one-hot actions
        tensordict.set("action", action.long().reshape(tensordict.batch_size))
        return tensordict

    @classmethod
    def from_checkpoint(cls, path: str | os.PathLike[str], device: str = "cpu", mode: str = "greedy",
                        ) -> "PolicyPlanner":
        """The policy of a training checkpoint.

        Raises:
            FileNotFoundError: no such file.
            ValueError: not a checkpoint of this project, or one whose parts do not fit.
        """
        from components.training.run_state.checkpoint import load_checkpoint

        state = load_checkpoint(Path(path))
        spec, variant = state.get("policy_spec"), state.get("variant")
        if not isinstance(spec, Mapping) or "trainer" not in state:
            raise ValueError(f"checkpoint {str(path)!r}: expected 'policy_spec' and 'trainer' entries")
        observation_transforms(variant)  # fail now, not in the middle of an evaluation
        net = build_network(spec, state["trainer"]).to(device)
        return cls(net, lambda: observation_transforms(variant), mode=mode, obs_dim=int(spec["obs_dim"]))

    @classmethod
    def from_shipped(cls, ctx: PlannerContext, name: str = "cleaner", mode: str = "greedy") -> "PolicyPlanner":
        """A policy shipped in the package (``components/policies/<name>.pt``, see its model card).

        Raises:
            ValueError: no shipped policy of that name.
        """
        from components.policies import shipped_policy_path

        if mode == "sample":
            torch.manual_seed(ctx.seed)
        return cls.from_checkpoint(shipped_policy_path(name), device=ctx.device, mode=mode)

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "PolicyPlanner":
        """The policy of ``ctx.checkpoint`` (``eval.checkpoint``).

        Raises:
            ValueError: no checkpoint given.
        """
        if not ctx.checkpoint:
            raise ValueError(f"eval.checkpoint: expected a checkpoint file of a trained policy, got {ctx.checkpoint!r}")
        if params.get("mode") == "sample":
            torch.manual_seed(ctx.seed)
        return cls.from_checkpoint(ctx.checkpoint, device=params.pop("device", ctx.device), **params)
