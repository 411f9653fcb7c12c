"""Greedy evaluation during training: does the policy clean the training map, how fast.

``greedy_episodes`` plays it through TorchRL's ``env.rollout``; it is the reference and the
fallback of ``components.training.greedy.fast.GreedyCheck``, which the training loop runs:
the same result without a TensorDict per step.
"""

from __future__ import annotations

import torch
from torch import nn
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type


@torch.no_grad()
def greedy_episodes(env: EnvBase, policy: nn.Module, max_steps: int) -> dict[str, float]:
    """Run one greedy episode in every row of ``env``; rows that finish early stay finished.

    Returns:
        ``cleaned_all`` (share of rows that cleaned everything), ``steps`` (mean steps of
        the rows, capped ones counted at the cap).
    """
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        rollout = env.rollout(max_steps, policy, break_when_all_done=True, break_when_any_done=False)
    done = rollout["next", "done"].squeeze(-1)
    terminated = rollout["next", "terminated"].squeeze(-1)
    # The first done of each row ends its episode.
    first = torch.where(done.any(-1), done.float().argmax(-1), torch.full_like(done[:, 0], done.shape[1] - 1,
                                                                              dtype=torch.long))
    rows = torch.arange(done.shape[0])
    cleaned = terminated[rows, first]
    steps = rollout["next", "step_count"].squeeze(-1)[rows, first].double()
    reachable = env.base_env.bank.reachable.to(rollout.device)[rollout["map_id"][:, 0]].double()
    left = rollout["next", "dirty_left"].squeeze(-1)[rows, first].double()
    coverage = ((reachable - left) / reachable).mean().item()
    return {"cleaned_all": cleaned.double().mean().item(), "steps": steps.mean().item(), "coverage": coverage}
