"""Zigzag: boustrophedon rows, as commercial cleaning robots sweep a room."""

from __future__ import annotations

import numpy as np

from components.planners.base import GridPlanner, RowState, State, ahead, is_dirty, is_free

EAST, NORTH, WEST, SOUTH = 0, 2, 4, 6


def _opposite(action: int) -> int:
    return (action + 4) % 8


class ZigzagPlanner(GridPlanner):
    """Sweep a row, step to the next row, sweep back; finish what obstacles leave over.

    Each row keeps a sweep direction ``d`` (east or west) and a row direction ``v``
    (south or north). At every decision:

    1. the tile ahead in ``d`` is dirty: move there;
    2. else the tile in ``v`` (or, failing that, ``-v``, which then becomes ``v``) is
       dirty: step to it and reverse ``d`` (the turn of the zigzag);
    3. else (the sweep is blocked or has run into cleaned tiles): travel by the shortest
       path to the nearest dirty tile and start a new sweep there, keeping ``d`` when the
       tile ahead is dirty, else reversing it when that side is dirty.

    On an empty H x W rectangle from a corner facing along a row this is exactly
    ``H * W - 1`` moves with 4 turn units (two 90-degree turns) per row change.
    Every plan ends on a dirty tile, so the room is always finished.

    The first sweep runs along the start heading's east/west component (east when it has
    none, or when that side is not dirty but the other is), and ``v`` starts south unless
    the tile south of the start is blocked.

    Args:
        block_corner_cutting: the env's diagonal rule.
    """

    def start_episode(self, row: RowState, grid: np.ndarray, state: State) -> None:
        r, c, h = state
        d = WEST if h in (3, 4, 5) else EAST
        if not is_dirty(grid, ahead((r, c), d)) and is_dirty(grid, ahead((r, c), _opposite(d))):
            d = _opposite(d)
        v = SOUTH if is_free(grid, ahead((r, c), SOUTH)) else NORTH
        row.memo.update(d=d, v=v, fresh=False)

    def new_plan(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        memo = row.memo
        tile = (state[0], state[1])
        if memo["fresh"]:
            memo["fresh"] = False
            if not is_dirty(grid, ahead(tile, memo["d"])) and is_dirty(grid, ahead(tile, _opposite(memo["d"]))):
                memo["d"] = _opposite(memo["d"])
        if is_dirty(grid, ahead(tile, memo["d"])):
            return [memo["d"]]
        for v in (memo["v"], _opposite(memo["v"])):
            if is_dirty(grid, ahead(tile, v)):
                memo["v"], memo["d"] = v, _opposite(memo["d"])
                return [v]
        memo["fresh"] = True
        return self.nearest_dirty(row, grid, state)
