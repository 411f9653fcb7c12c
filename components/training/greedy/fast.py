"""The greedy check of the training loop, without a TensorDict per step.

``greedy_episodes`` (``components.training.greedy.reference``) plays the argmax policy through
TorchRL's ``env.rollout``: a TensorDict per step, partial-step merges and a stack at the
end, about 42 ms for one 27-step episode of ``empty5x5``. :class:`GreedyCheck` plays the
same episodes in a tight loop over plain tensors: the ``CleaningEnv`` step kernel
(``kernel_numba`` on CPU, in place on fixed arrays; ``kernel_torch`` elsewhere), each
observation transform's own kernel or compute function
(``components.training.greedy.observers``), ``torch.cat`` as ``CatTensors`` does, and the
policy's network on that tensor. Its result (``cleaned_all``, ``steps``, ``coverage``) is
exactly ``greedy_episodes``'s (``tests/training/test_fast_greedy.py`` compares them): the
rollout also steps every row at every step (finished rows included; it only freezes their
records), so the network sees the same ``[N, D]`` batch; and the starts come from one
``_reset`` of the base env, the same draws from its generator as ``env.reset()``, so later
checks see the same starts too.

The fast path applies (``GreedyCheck.fast``) when
- the env is a ``TransformedEnv`` directly over a ``CleaningEnv`` whose transforms are those
  ``fast_observers.supported_stack`` accepts (the paper's TL, DNUT, full grid, RS, ES, the
  learned cleaner's ``DirtDistance``, ``CoarseMaps``, ``MoveMask``, ``ActionMask``,
  ``DistanceCost``, ``DirtProgress``, then one ``CatTensors``), and
- the policy is a categorical ``ProbabilisticActor`` over one ``TensorDictModule`` (PPO's
  actor: ``Categorical``, or ``MaskedCategorical`` for the cleaner), whose deterministic
  action is the distribution's mode as the actor takes it, or a ``QValueActor`` (DQN,
  Dueling DQN: argmax Q, masked as ``QValueModule`` masks).

Anywhere else (another transform, a nested ``TransformedEnv``, another kind of policy, e.g.
``benchmarks/training/vs_peers.py``'s SB3 wrapper) each call runs ``greedy_episodes``. The fast path
leaves the base env as the rollout does (reset, then stepped), but not the transforms'
state (the RS streak, the ES episode counters of the eval env): the next check resets the
streak anyway, and nothing reads the eval env's counters.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from tensordict.nn import (
    InteractionType,
    ProbabilisticTensorDictModule,
    ProbabilisticTensorDictSequential,
    TensorDictModule,
    TensorDictSequential,
)
from torch import nn
from torchrl.envs import EnvBase
from torchrl.modules import MaskedCategorical, QValueModule

from components.env import kernel_numba, kernel_torch
from components.env.env import CleaningEnv
from components.training.greedy.observers import BatchState, bind_observers, supported_stack
from components.training.fast_policy import lean_forward
from components.training.greedy.reference import greedy_episodes

#: The greedy action ``[N]`` from the keys the policy reads.
Actor = Callable[[dict[str, torch.Tensor]], torch.Tensor]
#: One env step on the state in place, from the actions: numpy ``terminated``, ``truncated``
#: (bool ``[N]``), ``steps`` and ``dirty`` (int64 ``[N]``) after it.
Stepper = Callable[[torch.Tensor], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]


def _categorical_actor(policy: ProbabilisticTensorDictSequential) -> Actor | None:
    """A categorical ``ProbabilisticActor``'s deterministic action, as the actor itself takes it."""
    modules = list(policy.module)
    if len(modules) != 2:
        return None
    net, prob = modules
    if (not isinstance(net, TensorDictModule) or isinstance(net, TensorDictSequential)
            or not isinstance(prob, ProbabilisticTensorDictModule) or len(net.out_keys) != 1
            or not issubclass(prob.distribution_class, (torch.distributions.Categorical, MaskedCategorical))):
        return None
    module, net_in, net_out = lean_forward(net.module), list(net.in_keys), net.out_keys[0]
    dist_keys = [k[-1] if isinstance(k, tuple) else k for k in prob.dist_keys]
    source = dict(zip(dist_keys, prob.in_keys))
    cls, kwargs = prob.distribution_class, dict(prob.distribution_kwargs)

    plain = cls is torch.distributions.Categorical and list(source) == ["logits"] and not kwargs

    def act(values: dict[str, torch.Tensor]) -> torch.Tensor:
        values = {**values, net_out: module(*(values[k] for k in net_in))}
        if plain:  # Categorical(logits=x).mode, op for op, without building the distribution
            logits = values[source["logits"]]
            logits = logits - logits.logsumexp(dim=-1, keepdim=True)
            return torch.softmax(logits, dim=-1).argmax(dim=-1)
        dist = cls(**{name: values[key] for name, key in source.items()}, **kwargs)
        return prob._dist_sample(dist, InteractionType.DETERMINISTIC)
    act.in_keys = [*net_in, *(k for k in prob.in_keys if k != net_out)]  # type: ignore[attr-defined]
    return act


def _q_actor(policy: TensorDictSequential) -> Actor | None:
    """A ``QValueActor``'s greedy action: argmax of the Q-values (masked as ``QValueModule`` masks)."""
    modules = list(policy.module)
    if len(modules) != 2 or not isinstance(modules[1], QValueModule):
        return None
    net, qmod = modules
    if (not isinstance(net, TensorDictModule) or isinstance(net, TensorDictSequential)
            or len(net.out_keys) != 1 or net.out_keys[0] != qmod.action_value_key
            or qmod.action_space != "categorical"):
        return None
    module, net_in, mask_key = lean_forward(net.module), list(net.in_keys), qmod.action_mask_key

    def act(values: dict[str, torch.Tensor]) -> torch.Tensor:
        q = module(*(values[k] for k in net_in))
        if mask_key is not None:
            q = torch.where(values[mask_key], q, torch.finfo(q.dtype).min)
        return torch.argmax(q, dim=-1).to(torch.long)
    act.in_keys = net_in + ([mask_key] if mask_key is not None else [])  # type: ignore[attr-defined]
    return act


def _actor(policy: nn.Module) -> Actor | None:
    """The plain-tensor greedy action of ``policy``, or None when it is of no known form."""
    if isinstance(policy, ProbabilisticTensorDictSequential):
        return _categorical_actor(policy)
    if isinstance(policy, TensorDictSequential):
        return _q_actor(policy)
    return None


class GreedyCheck:
    """The training loop's greedy check: one argmax episode in every row of ``env``.

    Args:
        env: the eval env (a ``TransformedEnv`` over a ``CleaningEnv``).
        policy: the trainer's acting policy (``trainer.policy``); its weights may change
            between calls (the check reads them at each call).

    Attributes:
        fast: whether the plain-tensor loop runs (see the module docstring for when);
            False: each call runs ``greedy_episodes``.
    """

    def __init__(self, env: EnvBase, policy: nn.Module) -> None:
        self.env, self.policy = env, policy
        stack, act = supported_stack(env), _actor(policy)
        if stack is not None and act is not None:
            observed = {k for t in stack[0] for k in t.out_keys}
            if not set(stack[1].in_keys) <= observed or not set(act.in_keys) <= observed | {stack[1].out_keys[0]}:
                stack = None  # the concatenation or the policy reads a key no observer writes
        self.fast = stack is not None and act is not None
        if self.fast:
            self._base: CleaningEnv = env.base_env  # type: ignore[assignment]
            self._transforms, cat, self._cap = stack  # type: ignore[misc]
            self._cat_in, self._cat_out = list(cat.in_keys), cat.out_keys[0]
            self._state = BatchState.like(self._base)

    def __call__(self, max_steps: int) -> dict[str, float]:
        """Play ``max_steps`` steps at most; the result of ``greedy_episodes`` (same values).

        Returns:
            ``cleaned_all`` (share of rows that cleaned everything), ``steps`` (mean steps,
            capped rows at the cap), ``coverage`` (mean share of reachable tiles cleaned).
        """
        if not self.fast:
            return greedy_episodes(self.env, self.policy, max_steps)
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps: expected a positive integer (steps to play), got {max_steps!r}")
        with torch.inference_mode():
            return self._play(max_steps)

    def _play(self, max_steps: int) -> dict[str, float]:
        base, s = self._base, self._state
        base._reset(None)  # the starts of env.reset(): the same draws from the env's generator
        s.load(base)
        # Bound at every call: settings, tables and weights are read as the transforms and the policy read them.
        observers, act = bind_observers(self._transforms, s), _actor(self.policy)
        step = self._numba_step() if base.backend == "numba" else self._torch_step()
        n, cap, cat_in, cat_out = base.n_envs, self._cap, self._cat_in, self._cat_out
        ended, end_clean = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        end_steps, end_left = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        for _ in range(max_steps):
            values: dict[str, torch.Tensor] = {}
            for observe in observers:
                values.update(observe())
            values[cat_out] = torch.cat([values[k] for k in cat_in], dim=-1)
            term, trunc, steps, dirty = step(act(values))  # type: ignore[misc]
            if cap is not None:  # EliteSet's own cap
                trunc = trunc | (~term & (steps >= cap))
            new = (term | trunc) & ~ended
            if new.any():
                end_steps[new], end_left[new], end_clean[new] = steps[new], dirty[new], term[new]
                ended |= new
                if ended.all():
                    break
        s.store(base)
        # Rows that never ended: their state after the last step (the rollout's last record).
        left = torch.from_numpy(np.where(ended, end_left, s.dirty.cpu().numpy())).double()
        steps_t = torch.from_numpy(np.where(ended, end_steps, s.steps.cpu().numpy())).double()
        reachable = base.bank.reachable.cpu()[s.map_id.cpu()].double()
        coverage = ((reachable - left) / reachable).mean().item()
        return {"cleaned_all": torch.from_numpy(end_clean).double().mean().item(), "steps": steps_t.mean().item(),
                "coverage": coverage}

    def _numba_step(self) -> Stepper:
        """The numba step kernel with the state as input and output (each row reads its tiles
        before it writes them, so in place gives the kernel's values) on fixed outputs."""
        base, a = self._base, self._state.arrays
        dtypes = (np.float32, np.float32, np.int64, np.float32, bool, bool, bool, bool)
        outs = [np.empty(base.n_envs, dtype=d) for d in dtypes]  # reward ... terminated, truncated
        state = (a["grid"], a["pos"], a["heading"], a["steps"], a["dirty"])
        rewards, block, env_cap = base._rewards_arr, base.block_corner_cutting, base.max_steps
        result = (outs[-2], outs[-1], a["steps"], a["dirty"])

        def step(action: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
            if kernel_numba.step_kernel(*state, action.numpy(), env_cap, rewards, block, *state, *outs):
                raise ValueError(f"action: expected headings in 0..7, got values {action.unique().tolist()}")
            return result
        return step

    def _torch_step(self) -> Stepper:
        """``kernel_torch.step_torch``, the env's step on other devices, copied into the state."""
        base, s = self._base, self._state

        def step(action: torch.Tensor) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
            out = kernel_torch.step_torch(s.grid, s.pos, s.heading, s.steps, s.dirty, action, base.max_steps,
                                          base.rewards, base.block_corner_cutting)
            for mine, key in ((s.grid, "grid"), (s.pos, "pos"), (s.heading, "heading"), (s.steps, "steps"),
                              (s.dirty, "dirty")):
                mine.copy_(out[key])
            return tuple(t.cpu().numpy() for t in (out["terminated"], out["truncated"], s.steps, s.dirty))
        return step


def greedy_check(env: EnvBase, policy: nn.Module, max_steps: int) -> dict[str, float]:
    """One greedy check, ``GreedyCheck(env, policy)(max_steps)``: ``greedy_episodes``'s result, fast."""
    return GreedyCheck(env, policy)(max_steps)
