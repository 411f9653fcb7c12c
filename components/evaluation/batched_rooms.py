"""Many rooms in one batched env: every room of a suite played at once, each with its own cap.

Row ``i`` of a ``CleaningEnv`` built with ``map_sampling="cycle"`` holds room ``i mod R``,
so ``R x K`` rows play ``K`` episodes of each of ``R`` rooms side by side. The env runs
to the largest cap; each row is scored as it stood at its own room's cap
(:func:`~components.evaluation.runner.run_episodes` with ``row_caps``), so the numbers
are those of one room at a time, in one pass of the batch instead of ``R``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from torchrl.envs import EnvBase

from components.evaluation.metrics import EpisodeMetrics
from components.evaluation.runner import Policy, base_env, run_episodes


def run_rooms(planner: Policy, env: EnvBase, caps: Sequence[int]) -> list[list[EpisodeMetrics]]:
    """Play one episode in every row of a multi-room ``env``; each room's episodes.

    Args:
        planner: a planner or policy; one with ``wrap_env(env)`` (a learned policy) gets
            the env wrapped by it.
        env: a ``CleaningEnv`` over ``R = len(caps)`` rooms with cycling rows (row ``i``
            holds room ``i mod R``), ``N = R x K`` rows, ``max_steps >= max(caps)``.
        caps: each room's episode cap.

    Returns:
        ``R`` lists of ``K`` episodes, in room order.

    Raises:
        ValueError: the env's rows, rooms or cap do not fit ``caps``.
    """
    base = base_env(env)
    rooms, n = len(caps), base.n_envs
    if rooms != len(base.bank) or n % rooms or base.map_sampling != "cycle":
        raise ValueError(f"env: expected {rooms} rooms in cycling rows, a multiple of {rooms} rows, got "
                         f"{len(base.bank)} rooms, {n} rows, map_sampling={base.map_sampling!r}")
    if max(caps) > base.max_steps:
        raise ValueError(f"caps: expected at most the env's max_steps {base.max_steps}, got {max(caps)}")
    if hasattr(planner, "wrap_env"):
        env = planner.wrap_env(env)
    row_caps = np.asarray([caps[i % rooms] for i in range(n)], dtype=np.int64)
    episodes, _ = run_episodes(planner, env, row_caps=row_caps)
    return [episodes[r::rooms] for r in range(rooms)]
