"""The map type: an obstacle mask, a start tile and a start heading."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from components.env.constants import DELTAS, N_HEADINGS, TILE_SIZE_M
from components.env.maps.errors import MapError


def reachable_mask(obstacles: np.ndarray, start: tuple[int, int],
                   block_corner_cutting: bool = False) -> np.ndarray:
    """Tiles the robot can reach from ``start`` by the SPEC's move rules (8-connected BFS).

    Args:
        obstacles: bool ``[H, W]``, True where a tile is an obstacle.
        start: ``(row, col)`` of the start tile; must be free.
        block_corner_cutting: also block a diagonal move when a side tile is an obstacle.

    Returns:
        bool ``[H, W]``, True for every tile reachable from ``start`` (start included).
    """
    h, w = obstacles.shape
    seen = np.zeros((h, w), dtype=bool)
    seen[start] = True
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in DELTAS:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or obstacles[nr, nc] or seen[nr, nc]:
                continue
            if block_corner_cutting and dr != 0 and dc != 0 and (obstacles[r, nc] or obstacles[nr, c]):
                continue
            seen[nr, nc] = True
            queue.append((nr, nc))
    return seen


@dataclass(frozen=True, eq=False)
class GridMap:
    """A room: ``obstacles[row, col]`` is True for an obstacle; outside the map is wall.

    Args:
        obstacles: bool array ``[H, W]``.
        start: ``(row, col)`` of the start tile (free).
        heading: start heading, 0..7 counter-clockwise from east (0 = east).
        name: a label used in reports and pictures.
        block_corner_cutting: the diagonal rule used for reachability (see SPEC section 2).

    Raises:
        MapError: no free tile, a start outside the map or on an obstacle, a bad heading.
    """

    obstacles: np.ndarray
    start: tuple[int, int]
    heading: int = 0
    name: str = "map"
    block_corner_cutting: bool = field(default=False)

    def __post_init__(self) -> None:
        obstacles = np.asarray(self.obstacles)
        if obstacles.ndim != 2 or obstacles.shape[0] < 1 or obstacles.shape[1] < 1:
            raise MapError(f"map {self.name!r}: expected a 2-D obstacle mask, got shape {obstacles.shape}")
        obstacles = obstacles.astype(bool, copy=True)
        obstacles.setflags(write=False)
        object.__setattr__(self, "obstacles", obstacles)
        if not (~obstacles).any():
            raise MapError(f"map {self.name!r}: expected at least one free tile, got none")
        start = (int(self.start[0]), int(self.start[1]))
        object.__setattr__(self, "start", start)
        h, w = obstacles.shape
        if not (0 <= start[0] < h and 0 <= start[1] < w):
            raise MapError(f"map {self.name!r}: start {start} is outside the {h}x{w} map "
                           f"(expected 0 <= row < {h}, 0 <= col < {w})")
        if obstacles[start]:
            raise MapError(f"map {self.name!r}: start {start} is on an obstacle; expected a free tile")
        if not (isinstance(self.heading, (int, np.integer)) and 0 <= int(self.heading) < N_HEADINGS):
            raise MapError(f"map {self.name!r}: expected heading in 0..7, got {self.heading!r}")
        object.__setattr__(self, "heading", int(self.heading))

    @property
    def height(self) -> int:
        return int(self.obstacles.shape[0])

    @property
    def width(self) -> int:
        return int(self.obstacles.shape[1])

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    @cached_property
    def reachable(self) -> np.ndarray:
        """bool ``[H, W]``: tiles reachable from the start (read-only)."""
        mask = reachable_mask(self.obstacles, self.start, self.block_corner_cutting)
        mask.setflags(write=False)
        return mask

    @property
    def free_tiles(self) -> int:
        return int((~self.obstacles).sum())

    @property
    def reachable_tiles(self) -> int:
        return int(self.reachable.sum())

    @property
    def unreachable(self) -> list[tuple[int, int]]:
        """Free tiles the start cannot reach: they can never be cleaned."""
        rows, cols = np.nonzero(~self.obstacles & ~self.reachable)
        return [(int(r), int(c)) for r, c in zip(rows, cols)]

    @property
    def lower_bound_m(self) -> float:
        """Shortest conceivable cleaning distance: (F - 1) straight moves, F reachable tiles."""
        return (self.reachable_tiles - 1) * TILE_SIZE_M

    def with_start(self, start: tuple[int, int], heading: int | None = None) -> "GridMap":
        """A copy of this map with another start (and heading)."""
        return GridMap(self.obstacles, start, self.heading if heading is None else heading,
                       self.name, self.block_corner_cutting)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GridMap):
            return NotImplemented
        return (self.shape == other.shape and bool((self.obstacles == other.obstacles).all())
                and self.start == other.start and self.heading == other.heading)

    def __hash__(self) -> int:
        return hash((self.shape, self.obstacles.tobytes(), self.start, self.heading))

    def __repr__(self) -> str:
        return (f"GridMap(name={self.name!r}, shape={self.shape}, start={self.start}, "
                f"heading={self.heading}, free={self.free_tiles}, reachable={self.reachable_tiles})")
