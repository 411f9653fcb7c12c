"""Greedy nearest-dirty: the shortest path to the nearest dirty tile, again and again."""

from __future__ import annotations

import numpy as np

from components.env.constants import CLEAN, DIRTY
from components.planners.base import GridPlanner, RowState, State, next_state
from components.planners.paths import GridGraph


class GreedyPlanner(GridPlanner):
    """Go to the nearest dirty tile by the shortest path; repeat until the room is clean.

    "Nearest" is path length in metres around obstacles (8-connected, the env's diagonal
    rule); among equally short paths the one with the fewest 45-degree turns wins, the
    turn from the current heading included (see :meth:`GridGraph.plan`). The path only
    crosses clean tiles (a dirty tile on it would be nearer), so it is planned once and
    followed to its end.

    Args:
        block_corner_cutting: the env's diagonal rule.
    """

    def new_plan(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        return self.nearest_dirty(row, grid, state)


def greedy_actions(graph: GridGraph, grid: np.ndarray, state: State, limit: int | None = None) -> list[int]:
    """The whole action sequence :class:`GreedyPlanner` takes from ``state`` on ``grid``.

    Args:
        graph: the map's graph.
        grid: int8 ``[H, W]`` env grid (not changed).
        state: ``(row, col, heading)`` at the start.
        limit: stop after this many actions (default: until no reachable dirty tile is left).

    Returns:
        The actions, in order.
    """
    work = np.array(grid, copy=True)
    work[state[0], state[1]] = CLEAN
    actions: list[int] = []
    while limit is None or len(actions) < limit:
        leg = graph.plan(work == DIRTY, (state[0], state[1]), state[2])
        if not leg:
            break
        for a in leg:
            state = next_state(graph, state, a)
            work[state[0], state[1]] = CLEAN
        actions.extend(leg)
    return actions if limit is None else actions[:limit]
