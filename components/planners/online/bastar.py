"""Online boustrophedon with backtracking (BA*, Viet et al. 2013)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from components.env.constants import DELTAS, DIRTY, N_HEADINGS
from components.planners.base import PlannerContext, State
from components.planners.online.base import OnlinePlanner, OnlineRow
from components.planners.online.search import DIRTY_TARGET, UNKNOWN_TARGET, move_ok, nearest_path
from components.planners.tours.lanes import turn_add

EAST, NORTH, WEST, SOUTH = 0, 2, 4, 6
#: Lane directions (the boustrophedon motion's first priority) and the shifts between lanes, by lane axis.
AXES: dict[str, tuple[tuple[int, int], tuple[int, int]]] = {
    "columns": ((NORTH, SOUTH), (EAST, WEST)),  # Viet et al.'s order: north, south, east, west
    "rows": ((EAST, WEST), (SOUTH, NORTH)),
}


def _turns(a: int, b: int) -> int:
    d = abs(a - b) % N_HEADINGS
    return min(d, N_HEADINGS - d)


class BAStarPlanner(OnlinePlanner):
    """Boustrophedon motions until blocked, then the shortest path to the best backtracking point.

    BA* (H. H. Viet, V.-H. Dang, M. N. U. Laskar, T. Chung, "BA*: an online complete
    coverage algorithm for cleaning robots", Applied Intelligence 39, 2013) covers an
    unknown room with *boustrophedon motions*: at each step the robot moves to the first
    uncovered free neighbour in a fixed priority, the two lane directions first (north,
    south) and the shifts between lanes after (east, west), which sweeps back-and-forth
    lanes. Where no neighbour is uncovered (a *critical point*) it looks up its
    *backtracking points*, covered tiles next to uncovered ones, takes the best, drives
    there by the shortest path over covered tiles (A* in the paper) and sweeps again.

    On this grid "uncovered free" is a known dirty tile, and the robot's view holds its 8
    neighbours (lidar footprint), so a motion never enters an unknown tile. Two choices of
    this implementation, each measured on ``suite:dev`` (``docs/planners.md``):

    - among the lane directions the one needing the smaller turn from the current heading
      goes first (Viet: always north first), and between lanes the robot keeps shifting
      the way it shifted last (Viet: always east first) unless ``viet_order``;
    - the best backtracking point is the known dirty tile of cheapest path in cleaning
      time, the turn into a lane direction at the arrival priced in (Viet: the nearest
      backtracking point by distance); the path is then followed to its end.

    Args:
        block_corner_cutting: the env's diagonal rule.
        axis: lanes along ``"columns"`` (north-south, the paper's) or ``"rows"``.
        viet_order: the paper's fixed priority (north, south, east, west).
        speed_mps, turn_s: the cleaning time the backtracking search prices.
    """

    def __init__(self, block_corner_cutting: bool = False, axis: str = "columns", viet_order: bool = False,
                 speed_mps: float = 0.3, turn_s: float = 0.5) -> None:
        super().__init__(block_corner_cutting, speed_mps, turn_s)
        if axis not in AXES:
            raise ValueError(f"axis: expected one of {sorted(AXES)}, got {axis!r}")
        self.axis = axis
        self.viet_order = bool(viet_order)
        lanes = AXES[axis][0]
        self._lane_add = np.minimum(turn_add(lanes[0], self.turn_units), turn_add(lanes[1], self.turn_units))

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "BAStarPlanner":
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def start_episode(self, row: OnlineRow, known: np.ndarray, state: State) -> None:
        row.memo["shift"] = AXES[self.axis][1][0]

    def _priority(self, row: OnlineRow, heading: int) -> Sequence[int]:
        lanes, shifts = AXES[self.axis]
        if self.viet_order:
            return (*lanes, *shifts)
        first = sorted(lanes, key=lambda a: _turns(heading, a))
        last = row.memo["shift"]
        return (*first, last, (last + 4) % N_HEADINGS)

    def _motion(self, row: OnlineRow, known: np.ndarray, state: State) -> int:
        """The boustrophedon motion's move from ``state``, or -1 at a critical point."""
        r, c, h = state
        for a in self._priority(row, h):
            if move_ok(known, r, c, a, self.block_corner_cutting) and \
                    known[r + DELTAS[a][0], c + DELTAS[a][1]] == DIRTY:
                if a in AXES[self.axis][1]:
                    row.memo["shift"] = a
                return a
        return -1

    def new_plan(self, row: OnlineRow, known: np.ndarray, state: State) -> list[int]:
        a = self._motion(row, known, state)
        if a >= 0:
            return [a]
        for targets, add in ((DIRTY_TARGET, self._lane_add), (UNKNOWN_TARGET, None)):
            path = nearest_path(known, state, self.scratch, targets=targets, turn_units=self.turn_units,
                                block_corner_cutting=self.block_corner_cutting, add=add)
            if path:
                return path
        return []
