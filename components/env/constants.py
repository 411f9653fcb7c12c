"""Constants shared by every part of the cleaning world (SPEC sections 1-2).

Coordinates are ``(row, col)`` everywhere, row 0 at the top. Headings are numbered
counter-clockwise from east, so "north" decreases the row index.
"""

from __future__ import annotations

import math

#: Tile codes stored in the env's ``"grid"`` (int8).
DIRTY: int = 0
CLEAN: int = 1
OBSTACLE: int = 2
TILE_NAMES: tuple[str, ...] = ("dirty", "clean", "obstacle")
#: The known map's code (``"known"``, with a range sensor) for a tile never seen; the
#: other tiles of ``"known"`` read the grid's codes above.
UNKNOWN: int = 3
KNOWN_TILE_NAMES: tuple[str, ...] = (*TILE_NAMES, "unknown")

#: Number of headings / actions.
N_HEADINGS: int = 8
HEADING_NAMES: tuple[str, ...] = ("E", "NE", "N", "NW", "W", "SW", "S", "SE")

#: ``(d_row, d_col)`` of one move in each heading (action order).
DELTAS: tuple[tuple[int, int], ...] = (
    (0, 1),  # 0 E
    (-1, 1),  # 1 NE
    (-1, 0),  # 2 N
    (-1, -1),  # 3 NW
    (0, -1),  # 4 W
    (1, -1),  # 5 SW
    (1, 0),  # 6 S
    (1, 1),  # 7 SE
)

#: Tile size in metres; a straight move covers one tile, a diagonal sqrt(2) tiles.
TILE_SIZE_M: float = 0.5
STRAIGHT_M: float = TILE_SIZE_M
DIAGONAL_M: float = TILE_SIZE_M * math.sqrt(2.0)

#: Default rewards (paper Fig. 3 and Fig. 4).
REWARD_DIRTY: float = 0.0
REWARD_CLEAN: float = -1.0
REWARD_OBSTACLE: float = -2.0
REWARD_PER_TURN: float = -0.5

#: The paper's episode cap on 5x5.
DEFAULT_MAX_STEPS: int = 500


def turn_units(heading: int, action: int) -> int:
    """Number of 45-degree units turned, the short way, from ``heading`` to ``action``."""
    d = abs(action - heading) % N_HEADINGS
    return min(d, N_HEADINGS - d)


def is_diagonal(action: int) -> bool:
    """Whether heading ``action`` is a diagonal move."""
    return action % 2 == 1
