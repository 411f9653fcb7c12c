"""Frontier-based cleaning (Yamauchi 1997): the nearest known dirty tile, else the nearest frontier."""

from __future__ import annotations

import numpy as np

from components.planners.base import State
from components.planners.online.base import OnlinePlanner, OnlineRow
from components.planners.online.search import DIRTY_TARGET, UNKNOWN_TARGET, nearest_path


class FrontierPlanner(OnlinePlanner):
    """Go to the nearest known dirty tile by path; with none known, to the nearest frontier.

    Yamauchi's frontier exploration ("A frontier-based approach for autonomous
    exploration", CIRA 1997) drives to the nearest boundary between known free space and
    unknown space, where the sensor shows something new. A cleaning robot must also clean
    what it has seen, so the nearest target is a known dirty tile first, and only when the
    robot knows of none, an unknown tile one legal move past the known free tiles (its
    path over known free tiles, the last move into the unknown).

    With the default ``lidar`` footprint (every radius holds the 8 neighbours) a tile the
    robot stood on has no unknown neighbour, so every frontier tile is a known dirty tile
    and the second rule never fires; with ``euclidean`` radius 1 it does (a diagonal never
    seen), and that last move may bump an obstacle.

    "Nearest" is the cheapest path in cleaning time (metres and 45-degree turns priced as
    ``speed_mps`` and ``turn_s``, see :mod:`~components.planners.online.search`), over
    tiles the robot knows to be free. The plan is made again whenever a new tile comes
    into view (a nearer dirty tile may have appeared): one bounded search a step.

    Args:
        block_corner_cutting: the env's diagonal rule.
        speed_mps, turn_s: the cleaning time the search prices.
    """

    replan_on_growth = True

    def new_plan(self, row: OnlineRow, known: np.ndarray, state: State) -> list[int]:
        for targets in (DIRTY_TARGET, UNKNOWN_TARGET):
            path = nearest_path(known, state, self.scratch, targets=targets, turn_units=self.turn_units,
                                block_corner_cutting=self.block_corner_cutting)
            if path:
                return path
        return []
