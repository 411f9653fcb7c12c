"""DAgger: label the states a learner visits with an expert's actions, for another round of cloning.

Behaviour cloning sees only the teacher's own states; a clone that strays meets states no
demonstration covers, and its errors compound (Ross et al., 2011). :func:`collect_on_policy`
lets the learner act (argmax, as it is deployed) while the expert, asked at every state,
says what it would do there. The expert's answers are targets only: as in cloning, they
never enter the observation.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from components.training.behaviour_cloning import Policy


def collect_on_policy(env: EnvBase, learner: Policy, expert: Policy,
                      keys: tuple[str, ...] = ("observation", "action_mask"),
                      max_steps: int | None = None) -> TensorDict:
    """One episode in every row of ``env`` driven by ``learner``, labelled by ``expert``.

    Args:
        env: the training env with its observation transforms (rows are not reset when done).
        learner: the policy that acts, greedily (``ExplorationType.DETERMINISTIC``).
        expert: reads the same tensordict and writes ``"action"``; a planner that keeps a plan
            per row must re-plan when the row is not where its plan expected (``GridPlanner``
            does).
        keys: the observation keys to keep (those absent from the env are skipped).
        max_steps: stop after this many steps (default: the env's episode cap).

    Returns:
        A flat tensordict ``[S]`` of every alive row's step: the ``keys`` and the expert's
        ``"action"``.
    """
    td = env.reset()
    kept = [k for k in keys if k in td.keys()]
    alive = torch.ones(td.batch_size[0], dtype=torch.bool)
    parts: list[TensorDict] = []
    steps = 0
    limit = max_steps if max_steps is not None else getattr(env, "max_steps", None) or 10**9
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        while alive.any() and steps < limit:
            label = expert(td).get("action").clone()
            td = learner(td)
            rows = alive.nonzero().squeeze(-1)
            parts.append(td.select(*kept)[rows].clone().set("action", label[rows]))
            td = env.step(td).get("next")
            alive &= ~td.get("done").reshape(-1)
            steps += 1
    return torch.cat(parts) if parts else TensorDict({}, batch_size=[0])
