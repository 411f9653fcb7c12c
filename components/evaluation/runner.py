"""Run planners and policies through the batched ``CleaningEnv``: one code path for all.

A planner is any TorchRL-compatible policy: a callable that takes the env's tensordict
``[N]`` and writes ``"action"``. :func:`run_episodes` plays one episode in every batch
row (no auto-reset) and builds the episode metrics from the env's report keys;
:func:`evaluate_planner` runs ``K`` episodes as ``N = K`` rows.

Example:
    >>> from components.env.env import CleaningEnv
    >>> from components.env.maps.rooms import load_room
    >>> from components.planners.zigzag import ZigzagPlanner
    >>> room = load_room("empty5x5")
    >>> result = evaluate_planner(ZigzagPlanner(), lambda n: CleaningEnv(room, n, max_steps=500), 1)
    >>> result.summary()["distance_m"]
    12.0
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from components.env.env import CleaningEnv
from components.evaluation.metrics import COVERAGE_MILESTONES, CleaningTime, EpisodeMetrics, summarize
from components.evaluation.path_array import PathArray, PathRecorder
from components.evaluation.progress import EvalProgress

#: Builds the env for ``n`` episodes (its batch size), with the evaluation's cap and seed.
EnvFactory = Callable[[int], EnvBase]
Policy = Callable[[TensorDictBase], TensorDictBase]
#: Up to this many rows an evaluation runs torch on one thread: a policy network on a few
#: rows gains nothing from threads, and on a busy machine each parallel op waited for a
#: core (a 3-row policy episode ran 7-10x slower with 2 threads than with 1).
SERIAL_ROWS = 256


@dataclass(frozen=True)
class PlannerResult:
    """The episodes of one planner on one map.

    Attributes:
        planner: its name.
        episodes: every episode's metrics.
        path: the first episode's ``(row, col, heading)`` states, start first (a compact
            :class:`PathArray`, read like a tuple of states).
        seconds: wall time of the run.
    """

    planner: str
    episodes: tuple[EpisodeMetrics, ...]
    path: PathArray
    seconds: float

    def summary(self, time_model: CleaningTime | None = None) -> dict[str, object]:
        """The planner's entry of ``results.json`` (``time_model`` prices ``cleaning_time_s``)."""
        return summarize(self.planner, self.episodes, self.path, time_model)


class _Tally:
    """Running per-row sums of the env's report keys while rows are alive."""

    def __init__(self, n: int, caps: np.ndarray | None = None, per_turn: float = 0.0) -> None:
        self.caps = caps  # each row's own episode cap (rows of several rooms), else the env's
        self.per_turn = float(per_turn)  # the env's reward a 45-degree turn unit
        self.alive = np.ones(n, dtype=bool)
        self.distance = np.zeros(n, dtype=np.float64)
        self.tile_reward = np.zeros(n, dtype=np.float64)
        self.turns = np.zeros(n, dtype=np.int64)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.revisits = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.dirty_left = np.zeros(n, dtype=np.int64)  # now while a row plays, at its end after
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        # Distance and turns when each coverage milestone was first reached (-1 turns: not yet).
        self.mark_distance = np.zeros((len(COVERAGE_MILESTONES), n), dtype=np.float64)
        self.mark_turns = np.full((len(COVERAGE_MILESTONES), n), -1, dtype=np.int64)
        self.need = np.zeros((len(COVERAGE_MILESTONES), n), dtype=np.int64)

    def start(self, td: TensorDictBase, reachable: np.ndarray) -> None:
        """Rows with nothing left to clean at reset (a one-tile room) end there, after 0 steps."""
        self.dirty_left = td.get("dirty_left").detach().cpu().numpy().reshape(-1).astype(np.int64)
        reach = np.asarray(reachable, dtype=np.int64)
        # Tiles clean at each milestone: ceil(share * reachable), free of float rounding.
        self.need = np.stack([np.ceil(np.round(q * reach, 9)).astype(np.int64) for q in COVERAGE_MILESTONES])
        self.reachable = reach
        self._mark(np.ones_like(self.alive))
        clean = self.dirty_left == 0
        self.terminated |= clean
        self.alive &= ~clean

    def _mark(self, rows: np.ndarray) -> None:
        """Record the milestones that ``rows`` reach with their current coverage."""
        covered = self.reachable - self.dirty_left
        hit = rows & (self.mark_turns < 0) & (covered >= self.need)
        if hit.any():
            self.mark_distance = np.where(hit, self.distance, self.mark_distance)
            self.mark_turns = np.where(hit, self.turns, self.mark_turns)

    def add(self, nxt: TensorDictBase) -> None:
        col = lambda key: nxt.get(key).detach().cpu().numpy().reshape(-1)  # noqa: E731
        a = self.alive
        collision = col("collision")
        self.distance += np.where(a, col("distance"), 0.0)
        self.tile_reward += np.where(a, col("tile_reward").astype(np.float64), 0.0)
        self.turns += np.where(a, col("turns"), 0)
        self.collisions += a & collision
        self.revisits += a & ~collision & ~col("new_tile")
        # Every step, not only at a row's end: the progress line reads coverage from it.
        self.dirty_left = np.where(a, col("dirty_left"), self.dirty_left)
        self._mark(a)
        done = col("done")
        if self.caps is not None:
            done = done | (col("step_count") >= self.caps)
        ended = a & done
        if ended.any():
            self.steps[ended] = col("step_count")[ended]
            self.terminated[ended] = col("terminated")[ended]
            self.truncated[ended] = ~self.terminated[ended]  # ended without being clean: cut at a cap
            self.alive = a & ~done

    def episodes(self, reachable: np.ndarray) -> list[EpisodeMetrics]:
        return [EpisodeMetrics(int(self.steps[i]), float(self.distance[i]), int(self.turns[i]),
                               int(self.collisions[i]), int(self.revisits[i]),
                               float((reachable[i] - self.dirty_left[i]) / reachable[i]),
                               bool(self.terminated[i]), bool(self.truncated[i] and not self.terminated[i]),
                               float(self.tile_reward[i] + self.per_turn * self.turns[i]),
                               tuple(None if self.mark_turns[k, i] < 0 else
                                     (float(self.mark_distance[k, i]), int(self.mark_turns[k, i]))
                                     for k in range(len(COVERAGE_MILESTONES))))
                for i in range(len(self.steps))]


def _record(path: PathRecorder, td: TensorDictBase) -> None:
    pos = td.get("position")[0]
    path.append(int(pos[0]), int(pos[1]), int(td.get("heading").reshape(-1)[0]))


def base_env(env: EnvBase) -> CleaningEnv:
    """The ``CleaningEnv`` under ``env`` (itself, or a ``TransformedEnv``'s base).

    Raises:
        TypeError: no ``CleaningEnv`` underneath.
    """
    base = env.base_env if isinstance(env, TransformedEnv) else env
    if not isinstance(base, CleaningEnv):
        raise TypeError(f"env: expected a CleaningEnv (or a TransformedEnv over one), got {type(env).__name__}")
    return base


def run_episodes(policy: Policy, env: EnvBase,
                 row_caps: np.ndarray | None = None) -> tuple[list[EpisodeMetrics], PathArray]:
    """Play one episode in every row of ``env`` with ``policy``; rows are not reset.

    Args:
        policy: reads the env's tensordict, writes ``"action"`` (a planner or a policy
            module); its ``reset()`` is called first when it has one. Modules run
            deterministically (``ExplorationType.DETERMINISTIC``) and without gradients.
        env: a ``CleaningEnv``, or a ``TransformedEnv`` over one (transforms add
            observations; the report keys the metrics are built from are the env's own).
            Every episode ends at termination or at the env's ``max_steps``.
        row_caps: int ``[N]``: each row's own cap (at most the env's ``max_steps``), for
            rows of different rooms; a row is scored as it stood at its cap.

    Memory is bounded by the room, not by the episode: only the current step's tensordict
    is alive at a time, and row 0's path is kept as a compact array (12 bytes a state).

    Returns:
        Every row's metrics, and row 0's path (start state first, one state a step).
    """
    base = base_env(env)
    if hasattr(policy, "reset"):
        policy.reset()
    tally = _Tally(base.n_envs, None if row_caps is None else np.asarray(row_caps, dtype=np.int64),
                   per_turn=base.rewards[3])
    path = PathRecorder()
    threads = torch.get_num_threads()
    if base.n_envs <= SERIAL_ROWS:
        torch.set_num_threads(1)
    try:
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            reachable = _play(policy, env, tally, path)
    finally:
        torch.set_num_threads(threads)
    return tally.episodes(reachable), path.freeze()


def _play(policy: Policy, env: EnvBase, tally: _Tally, path: PathRecorder) -> np.ndarray:
    """Play every row to its end; returns each row's reachable tile count."""
    td = env.reset()
    reachable = base_env(env).bank.reachable.cpu().numpy()[td.get("map_id").cpu().numpy()]
    tally.start(td, reachable)
    _record(path, td)
    progress, step = EvalProgress(type(policy).__name__), 0
    try:
        while tally.alive.any():
            td = _step(policy, env, td, tally, path)
            step += 1
            progress.update(step, tally.alive, tally.dirty_left, reachable)
    finally:
        progress.close()
    return reachable


def _step(policy: Policy, env: EnvBase, td: TensorDictBase, tally: _Tally, path: PathRecorder) -> TensorDictBase:
    """One step of every row; the next state."""
    first_alive = bool(tally.alive[0])
    # pop, not get: a "next" left inside the previous tensordict would chain every
    # step's state (a full grid each) to the reset one for the whole episode.
    nxt = env.step(policy(td)).pop("next")
    tally.add(nxt)
    if first_alive:
        _record(path, nxt)
    return nxt  # the next state, done flags included (what step_mdp keeps, without its copying)


def evaluate_planner(planner: Policy, make_env: EnvFactory, episodes: int, *, name: str | None = None,
                     replicate: bool = True) -> PlannerResult:
    """Run ``episodes`` episodes of ``planner``, as ``N = episodes`` rows of one batched env.

    A planner marked ``deterministic`` on a one-map env with fixed starts plays the same
    episode in every row, so (with ``replicate``) it is played once and repeated. A planner
    with a ``wrap_env(env)`` method (a learned policy) gets the env wrapped by it (its
    observation transforms).

    Args:
        planner: a planner or policy (see :func:`run_episodes`).
        make_env: builds the env for ``n`` rows.
        episodes: K >= 1.
        name: the planner's name in the result (default: its class name).
        replicate: allow the one-episode shortcut for deterministic planners.

    Raises:
        ValueError: ``episodes`` is not a positive integer.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: expected a positive integer, got {episodes!r}")
    t0 = time.perf_counter()
    env = make_env(1)
    base = base_env(env)
    same = (replicate and getattr(planner, "deterministic", False) and base.start_mode == "fixed"
            and len(base.bank) == 1)
    if not same and episodes > 1:
        env = make_env(episodes)
    if hasattr(planner, "wrap_env"):
        env = planner.wrap_env(env)
    results, path = run_episodes(planner, env)
    if same:
        results = results * episodes
    label = name or type(planner).__name__
    return PlannerResult(label, tuple(results), path, time.perf_counter() - t0)
