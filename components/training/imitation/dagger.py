"""DAgger: label the states a learner visits with an expert's actions, for another round of cloning.

Behaviour cloning sees only the teacher's own states; a clone that strays meets states no
demonstration covers, and its errors compound (Ross et al., 2011). :func:`collect_on_policy`
lets the learner act (argmax, as it is deployed) while the expert, asked at every state,
says what it would do there. The expert's answers are targets only: as in cloning, they
never enter the observation.
"""

from __future__ import annotations

from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from components.training.imitation.behaviour_cloning import Policy, collect_demonstrations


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
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        return collect_demonstrations(env, expert, keys, max_steps, driver=learner)
