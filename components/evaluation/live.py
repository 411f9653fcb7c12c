"""One episode played step by step, for a live viewer: the state and running counters.

:func:`~components.evaluation.runner.run_episodes` plays whole episodes as fast as it
can; a viewer needs one step at a time, with the room, the robot and the episode's
counters after each. :class:`LiveEpisode` plays a planner or policy in a one-row env
exactly as the runner does (same wrapping, same exploration mode), so a watched episode
and an evaluated one follow the same rules and count the same way.

Example:
    >>> from components.env.env import CleaningEnv
    >>> from components.env.maps.rooms import load_room
    >>> from components.planners.zigzag import ZigzagPlanner
    >>> room = load_room("empty5x5")
    >>> live = LiveEpisode(ZigzagPlanner(), CleaningEnv(room, 1, max_steps=500))
    >>> live.step().step
    1
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from components.env.maps.grid_map import GridMap
from components.evaluation.runner import Policy, base_env


@dataclass(frozen=True)
class LiveFrame:
    """The world after ``step`` steps of the current episode.

    Attributes:
        gmap: the room.
        grid: int8 ``[H, W]`` tile codes (0 dirty, 1 clean, 2 obstacle; the env's grid cut
            to the map, so free tiles the start cannot reach read as obstacles).
        position: ``(row, col)`` of the robot.
        heading: 0..7, counter-clockwise from east.
        step: steps taken.
        distance_m: metres moved.
        rotations: 45-degree turn units.
        collisions: steps into an obstacle or the wall.
        coverage: share of the reachable tiles that are clean (the start tile counts).
        clean_tiles: reachable tiles that are clean.
        reachable_tiles: tiles the start can reach.
        terminated: no dirty tile left.
        truncated: cut at the episode cap.
        episode: 1 for the first episode, counting restarts.
        known: int8 ``[H, W]``, the env's known map with a range sensor (3: not seen yet), else None.
        sensor: the sensor's ``(radius, metric)``, else None.
    """

    gmap: GridMap
    grid: np.ndarray
    position: tuple[int, int]
    heading: int
    step: int
    distance_m: float
    rotations: int
    collisions: int
    coverage: float
    clean_tiles: int
    reachable_tiles: int
    terminated: bool
    truncated: bool
    episode: int
    known: np.ndarray | None = None
    sensor: tuple[int, str] | None = None

    @property
    def done(self) -> bool:
        return self.terminated or self.truncated


class LiveEpisode:
    """Play ``policy`` in row 0 of ``env`` one step at a time.

    Args:
        policy: a planner or policy (reads the env's tensordict, writes ``"action"``); one
            with ``wrap_env`` (a trained policy) gets the env wrapped by it, one with
            ``reset`` is reset at every new episode.
        env: a one-row ``CleaningEnv`` (or a ``TransformedEnv`` over one).

    Raises:
        ValueError: the env has more than one row.
        TypeError: no ``CleaningEnv`` under ``env``.
    """

    def __init__(self, policy: Policy, env: EnvBase) -> None:
        base = base_env(env)
        if base.n_envs != 1:
            raise ValueError(f"env: expected a one-row CleaningEnv (n_envs=1), got n_envs={base.n_envs}")
        self.policy = policy
        self.env = policy.wrap_env(env) if hasattr(policy, "wrap_env") else env
        self.base = base
        self.episode = 0
        self.frame = self.reset()

    def reset(self) -> LiveFrame:
        """Start a new episode and return its first frame."""
        if hasattr(self.policy, "reset"):
            self.policy.reset()
        self._td = self.env.reset()
        self.episode += 1
        self._sums = {"distance": 0.0, "turns": 0, "collision": 0}
        self.frame = self._frame(self._td, terminated=False, truncated=False)
        return self.frame

    def step(self) -> LiveFrame:
        """One step (none once the episode is over); the frame after it."""
        if self.frame.done:
            return self.frame
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            nxt = self.env.step(self.policy(self._td)).get("next")
        self._sums["distance"] += float(nxt.get("distance")[0])
        self._sums["turns"] += int(nxt.get("turns")[0])
        self._sums["collision"] += int(nxt.get("collision")[0])
        self._td = nxt
        self.frame = self._frame(nxt, bool(nxt.get("terminated")[0]), bool(nxt.get("truncated")[0]))
        return self.frame

    def _frame(self, td: TensorDictBase, terminated: bool, truncated: bool) -> LiveFrame:
        map_id = int(td.get("map_id")[0])
        gmap = self.base.maps[map_id]
        h, w = gmap.shape
        grid = td.get("grid")[0, :h, :w].cpu().numpy().copy()
        reachable = int(self.base.bank.reachable[map_id])
        dirty_left = int((grid == 0).sum())
        pos = td.get("position")[0]
        known = td.get("known", None)
        known = None if known is None else known[0, :h, :w].cpu().numpy().copy()
        sensor = None if self.base.sensor is None else (self.base.sensor_radius, self.base.sensor_metric)
        return LiveFrame(gmap=gmap, grid=grid, position=(int(pos[0]), int(pos[1])),
                         heading=int(td.get("heading").reshape(-1)[0]), step=int(td.get("step_count")[0, 0]),
                         distance_m=self._sums["distance"], rotations=self._sums["turns"],
                         collisions=self._sums["collision"], coverage=(reachable - dirty_left) / reachable,
                         clean_tiles=reachable - dirty_left, reachable_tiles=reachable,
                         terminated=terminated, truncated=truncated and not terminated, episode=self.episode,
                         known=known, sensor=sensor)
