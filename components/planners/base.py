"""The common base of the classical planners: TorchRL-compatible policies on the env's state.

A planner is a :class:`tensordict.nn.TensorDictModuleBase`: it reads ``"grid"``,
``"position"``, ``"heading"`` (and ``"step_count"``, ``"done"`` when present) of a
batched tensordict ``[N]`` and writes ``"action"`` int64 ``[N]``, so it can be handed
to ``env.rollout``, a collector or :func:`components.evaluation.runner.evaluate_planner`
like any learned policy.

:class:`GridPlanner` loops over the rows (planners are references, not training-speed
code) and keeps per row a cached plan: the remaining actions and the state the robot is
expected to be in next. A plan is dropped whenever the row's state is not the expected
one (a reset, a new map, someone else moved the robot), so planners are closed-loop.
Each map's :class:`~components.planners.paths.GridGraph` is built once and cached by its
obstacle layout.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from components.env.constants import DELTAS, DIRTY, OBSTACLE
from components.planners.paths import GridGraph

#: A robot state: ``(row, col, heading)``.
State = tuple[int, int, int]


@dataclass(frozen=True)
class PlannerContext:
    """What a planner factory may need to know about the evaluation it serves.

    Attributes:
        block_corner_cutting: the env's diagonal rule.
        seed: seed of a planner's own random draws.
        checkpoint: a trained policy's checkpoint file (``eval.checkpoint``), if any.
        device: torch device of the env.
        options: anything else a planner of your own needs (plain values).
    """

    block_corner_cutting: bool = False
    seed: int = 0
    checkpoint: str | None = None
    device: str = "cpu"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass
class RowState:
    """Per-row memory of a :class:`GridPlanner`.

    Attributes:
        graph: the row's map graph.
        key: the obstacle layout the graph was built from.
        map_id: the env's ``"map_id"`` of the row when the graph was built (None: not given).
        plan: remaining actions, next last (``plan.pop()`` gives the next one).
        expect: the state the next plan action is meant to be taken from.
        memo: planner-specific values (sweep directions, a tour's plan, ...).
    """

    graph: GridGraph
    key: bytes
    map_id: int | None = None
    plan: list[int] = field(default_factory=list)
    expect: State | None = None
    memo: dict[str, Any] = field(default_factory=dict)


def next_state(graph: GridGraph, state: State, action: int) -> State:
    """The state after ``action`` from ``state`` by the SPEC rules (blocked: turn only)."""
    r, c, _ = state
    target = graph.step(graph.flat((r, c)), action)
    if target < 0:
        return (r, c, action)
    nr, nc = graph.tile(target)
    return (nr, nc, action)


def is_dirty(grid: np.ndarray, tile: tuple[int, int]) -> bool:
    """Whether ``tile`` is inside ``grid`` and dirty."""
    r, c = tile
    return 0 <= r < grid.shape[0] and 0 <= c < grid.shape[1] and grid[r, c] == DIRTY


def is_free(grid: np.ndarray, tile: tuple[int, int]) -> bool:
    """Whether ``tile`` is inside ``grid`` and not an obstacle."""
    r, c = tile
    return 0 <= r < grid.shape[0] and 0 <= c < grid.shape[1] and grid[r, c] != OBSTACLE


def ahead(tile: tuple[int, int], action: int) -> tuple[int, int]:
    """The tile one move from ``tile`` in direction ``action``."""
    return (tile[0] + DELTAS[action][0], tile[1] + DELTAS[action][1])


def as_batch(td: TensorDictBase, map_key: str = "grid", hint: str = "") -> tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``td[map_key] [N,H,W]`` (the grid), ``position [N,2]``, ``heading [N]``, ``step_count [N]``, ``done [N]``.

    ``hint`` follows the missing key's name in the error (where the key depends on the env).

    Raises:
        ValueError: a tensordict without a batch dimension or without the env's keys.
    """
    if td.batch_dims != 1:
        raise ValueError(f"expected a tensordict of batch shape [N] from CleaningEnv, got {tuple(td.batch_size)}")
    for key in (map_key, "position", "heading"):
        if key not in td.keys():
            raise ValueError(f"expected the env key {key!r}{hint} in the tensordict, got keys {sorted(td.keys())}")
    grid = td.get(map_key).detach().cpu().numpy()
    pos = td.get("position").detach().cpu().numpy()
    heading = td.get("heading").detach().cpu().numpy().reshape(-1)
    steps = td.get("step_count", None)
    done = td.get("done", None)
    steps = None if steps is None else steps.detach().cpu().numpy().reshape(-1)
    done = None if done is None else done.detach().cpu().numpy().reshape(-1)
    return grid, pos, heading, steps, done


def _column(td: TensorDictBase, key: str) -> np.ndarray | None:
    """``td[key]`` as a flat numpy array, or None when ``td`` has no such key."""
    value = td.get(key, None)
    return None if value is None else value.detach().cpu().numpy().reshape(-1)


class GridPlanner(TensorDictModuleBase):
    """Base of the row-by-row planners: plan caching, graph caching, done rows.

    Subclasses implement :meth:`new_plan`, called whenever a row has no valid plan left.
    Rows that are done, or have no dirty tile left, keep their heading (a no-turn action).

    Args:
        block_corner_cutting: the env's diagonal rule (it decides which moves exist).
    """

    in_keys = ["grid", "position", "heading", "map_id", "step_count"]
    out_keys = ["action"]
    #: Whether the same start always gives the same episode (the runner may replicate it).
    deterministic: bool = True

    def __init__(self, block_corner_cutting: bool = False) -> None:
        super().__init__()
        self.block_corner_cutting = bool(block_corner_cutting)
        self._graphs: dict[bytes, GridGraph] = {}
        self._rows: dict[int, RowState] = {}

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "GridPlanner":
        """The planner for an evaluation described by ``ctx`` (the config registry's factory)."""
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def reset(self) -> None:
        """Forget every row's plan (the next call starts afresh)."""
        self._rows.clear()

    @staticmethod
    def layout_key(grid: np.ndarray) -> bytes:
        """A key of an env grid's obstacle layout (shape included)."""
        h, w = grid.shape
        return h.to_bytes(4, "little") + w.to_bytes(4, "little") + np.packbits(grid == OBSTACLE).tobytes()

    def graph_for(self, grid: np.ndarray) -> tuple[GridGraph, bytes]:
        """The cached graph of an env grid's obstacle layout, and its key."""
        key = self.layout_key(grid)
        graph = self._graphs.get(key)
        if graph is None:
            graph = self._graphs[key] = GridGraph(grid == OBSTACLE, self.block_corner_cutting)
        return graph, key

    def _row(self, i: int, grid: np.ndarray, state: State, fresh: bool, map_id: int | None) -> RowState:
        row = self._rows.get(i)
        if (row is not None and not fresh and map_id is not None and row.map_id == map_id
                and row.expect == state and row.graph.shape == grid.shape):
            # The robot is where this row's last action took it, on the same map: the same
            # episode, whose obstacles cannot have changed (a layout key is O(H*W) a step).
            return row
        if row is None or fresh or row.key != self.layout_key(grid):
            graph, key = self.graph_for(grid)
            row = self._rows[i] = RowState(graph, key, map_id)
            self.start_episode(row, grid, state)
        row.map_id = map_id
        return row

    def start_episode(self, row: RowState, grid: np.ndarray, state: State) -> None:
        """Hook: a row starts a new episode (or is seen first) in ``state``; ``row.memo`` is empty."""

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        grid, pos, heading, steps, done = as_batch(tensordict)
        # The env's own counts, when given, spare a scan of every grid each step.
        left, map_ids = (_column(tensordict, key) for key in ("dirty_left", "map_id"))
        action = heading.astype(np.int64).copy()
        for i in range(grid.shape[0]):
            if done is not None and done[i]:
                continue
            g = grid[i]
            if (left[i] == 0) if left is not None else not (g == DIRTY).any():
                continue
            state = (int(pos[i, 0]), int(pos[i, 1]), int(heading[i]))
            row = self._row(i, g, state, steps is not None and steps[i] == 0,
                            None if map_ids is None else int(map_ids[i]))
            action[i] = self._act(row, g, state)
        tensordict.set("action", torch.as_tensor(action, device=tensordict.device))
        return tensordict

    def _act(self, row: RowState, grid: np.ndarray, state: State) -> int:
        if not row.plan or row.expect != state:
            plan = self.new_plan(row, grid, state)
            if not plan:
                return state[2]
            row.plan = list(reversed(plan))
        a = row.plan.pop()
        row.expect = next_state(row.graph, state, a)
        return a

    def new_plan(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        """The next actions for a row in ``state`` on ``grid`` (at least one dirty tile left)."""
        raise NotImplementedError(f"{type(self).__name__} must implement new_plan")

    def nearest_dirty(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        """Shortest path (metres, then turns) to the nearest dirty tile."""
        return row.graph.plan(grid == DIRTY, (state[0], state[1]), state[2])
