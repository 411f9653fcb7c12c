"""Behaviour cloning: a warm start for a policy from a planner's paths, before PPO.

:func:`collect_demonstrations` plays a planner (e.g. the LKH tour) through the training
env's own observation transforms and keeps, for every step, what the policy would have
seen and what the planner did. :func:`clone_policy` then fits the actor's action
distribution to those actions (cross-entropy through the actor's own, possibly masked,
distribution). The planner's choices never enter the observation: they are only the
targets of a supervised loss, and PPO takes over from the cloned weights.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.envs import EnvBase

Policy = Callable[[TensorDictBase], TensorDictBase]


@dataclass
class CloneConfig:
    """Behaviour-cloning settings.

    Args:
        epochs: passes over the demonstrations.
        batch_size: samples per gradient step.
        lr: Adam learning rate.
    """

    epochs: int = 20
    batch_size: int = 1024
    lr: float = 3e-3

    def __post_init__(self) -> None:
        for name in ("epochs", "batch_size"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"behaviour cloning {name}: expected a positive integer, got {value!r}")
        if not 0.0 < self.lr < 1.0:
            raise ValueError(f"behaviour cloning lr: expected a value in (0, 1), got {self.lr!r}")


def collect_demonstrations(env: EnvBase, planner: Policy, keys: tuple[str, ...] = ("observation", "action_mask"),
                           max_steps: int | None = None, driver: Policy | None = None) -> TensorDict:
    """One episode in every row of ``env``: the ``keys`` seen at each state and ``planner``'s ``"action"``.

    Args:
        env: the training env with its observation transforms (no auto-reset is used).
        planner: reads the env's tensordict, writes ``"action"``: the label of each state.
        keys: the observation keys to keep (those absent from the env are skipped).
        max_steps: stop after this many steps (default: the env's episode cap).
        driver: who acts, when not ``planner`` itself (DAgger: the learner drives, the
            planner labels; :func:`~components.training.imitation.dagger.collect_on_policy`).

    Returns:
        A flat tensordict ``[S]`` of every alive row's step.
    """
    td = env.reset()
    kept = [k for k in keys if k in td.keys()]
    alive = torch.ones(td.batch_size[0], dtype=torch.bool)
    parts: list[TensorDict] = []
    steps = 0
    limit = max_steps if max_steps is not None else getattr(env, "max_steps", None) or 10**9
    with torch.no_grad():
        while alive.any() and steps < limit:
            td = planner(td)
            rows = alive.nonzero().squeeze(-1)
            parts.append(td.select(*kept, "action")[rows].clone())
            if driver is not None:
                td = driver(td)
            td = env.step(td).get("next")
            alive &= ~td.get("done").reshape(-1)
            steps += 1
    return torch.cat(parts) if parts else TensorDict({}, batch_size=[0])


def clone_policy(actor: nn.Module, demos: TensorDictBase, config: CloneConfig,
                 on_epoch: Callable[[int, float, float], None] | None = None) -> dict[str, float]:
    """Fit ``actor``'s action distribution to ``demos["action"]`` by cross-entropy.

    Args:
        actor: a TorchRL ``ProbabilisticActor`` (``get_dist`` gives its distribution).
        demos: from :func:`collect_demonstrations`.
        config: epochs, batch size, learning rate.
        on_epoch: called with ``(epoch, mean loss, accuracy)`` after each epoch.

    Returns:
        The last epoch's ``loss`` and ``accuracy`` (share of argmax actions equal to the planner's).
    """
    size = demos.batch_size[0]
    if size == 0:
        raise ValueError("demonstrations: expected at least one step, got none")
    optim = torch.optim.Adam(actor.parameters(), lr=config.lr)
    result = {"loss": float("nan"), "accuracy": float("nan")}
    for epoch in range(config.epochs):
        perm = torch.randperm(size)
        total, hits = 0.0, 0
        for start in range(0, size, config.batch_size):
            batch = demos[perm[start:start + config.batch_size]]
            dist = actor.get_dist(batch.clone())
            target = batch.get("action")
            loss = -dist.log_prob(target).mean()
            optim.zero_grad(set_to_none=True)
            loss.backward()
            optim.step()
            total += float(loss.detach()) * target.numel()
            hits += int((dist.probs.argmax(-1) == target).sum())
        result = {"loss": total / size, "accuracy": hits / size}
        if on_epoch is not None:
            on_epoch(epoch, result["loss"], result["accuracy"])
    return result
