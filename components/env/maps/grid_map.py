"""The map type: an obstacle mask, a start tile and a start heading."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np

from components.env.constants import DELTAS, N_HEADINGS, TILE_SIZE_M
from components.env.maps.errors import MapError, StartError


_DR = np.array([d[0] for d in DELTAS], dtype=np.int64)
_DC = np.array([d[1] for d in DELTAS], dtype=np.int64)


@numba.njit(cache=True, nogil=True)
def _flood(obstacles, first, block, labels, label, queue):  # pragma: no cover - compiled
    """Give ``label`` to every free tile reachable from flat tile ``first``; returns their count."""
    h, w = obstacles.shape
    labels[first // w, first % w] = label
    queue[0] = first
    head, tail = 0, 1
    while head < tail:
        r, c = queue[head] // w, queue[head] % w
        head += 1
        for k in range(8):
            dr, dc = _DR[k], _DC[k]
            nr, nc = r + dr, c + dc
            if nr < 0 or nr >= h or nc < 0 or nc >= w or obstacles[nr, nc] or labels[nr, nc] >= 0:
                continue
            if block and dr != 0 and dc != 0 and (obstacles[r, nc] or obstacles[nr, c]):
                continue
            labels[nr, nc] = label
            queue[tail] = nr * w + nc
            tail += 1
    return tail


@numba.njit(cache=True, nogil=True)
def _label_parts(obstacles, block):  # pragma: no cover - compiled
    """Connected parts of the free floor in one pass: labels (-1 obstacle), sizes and first tiles."""
    h, w = obstacles.shape
    labels = np.full((h, w), -1, dtype=np.int32)
    queue = np.empty(h * w, dtype=np.int64)
    sizes, firsts = np.empty(h * w, dtype=np.int64), np.empty(h * w, dtype=np.int64)
    n = 0
    for first in range(h * w):
        if obstacles[first // w, first % w] or labels[first // w, first % w] >= 0:
            continue
        sizes[n] = _flood(obstacles, first, block, labels, n, queue)
        firsts[n] = first
        n += 1
    return labels, sizes[:n], firsts[:n]


def reachable_mask(obstacles: np.ndarray, start: tuple[int, int],
                   block_corner_cutting: bool = False) -> np.ndarray:
    """Tiles the robot can reach from ``start`` by the SPEC's move rules (8-connected BFS).

    One compiled flood fill, linear in the map's tiles (a Python BFS took 6 s a million tiles).

    Args:
        obstacles: bool ``[H, W]``, True where a tile is an obstacle.
        start: ``(row, col)`` of the start tile; must be free.
        block_corner_cutting: also block a diagonal move when a side tile is an obstacle.

    Returns:
        bool ``[H, W]``, True for every tile reachable from ``start`` (start included).
    """
    obstacles = np.ascontiguousarray(obstacles, dtype=bool)
    h, w = obstacles.shape
    labels = np.full((h, w), -1, dtype=np.int32)
    queue = np.empty(h * w, dtype=np.int64)
    _flood(obstacles, int(start[0]) * w + int(start[1]), bool(block_corner_cutting), labels, 0, queue)
    return labels == 0


def default_start(obstacles: np.ndarray, block_corner_cutting: bool = False) -> tuple[int, int] | None:
    """Where a map with no start puts the robot (SPEC section 9), or ``None`` with no free tile.

    The first free tile in reading order (top row first, left to right) of the largest
    connected part of the free floor, connected by the move rules (8 neighbours; with
    ``block_corner_cutting`` no diagonal past an obstacle side tile). Ties go to the part
    whose first tile comes first. Real floor plans hold small pockets (a cupboard, a
    scanning artefact): the first free tile overall can lie in one of them. One labelling
    pass finds every part (a map of 250,000 one-tile pockets once took a BFS each).
    """
    obstacles = np.ascontiguousarray(obstacles, dtype=bool)
    _, sizes, firsts = _label_parts(obstacles, bool(block_corner_cutting))
    if not sizes.size:
        return None
    first = int(firsts[int(np.argmax(sizes))])  # argmax: the first of equal sizes, parts in reading order
    return divmod(first, obstacles.shape[1])


@dataclass(frozen=True, eq=False)
class GridMap:
    """A room: ``obstacles[row, col]`` is True for an obstacle; outside the map is wall.

    Args:
        obstacles: bool array ``[H, W]``.
        start: ``(row, col)`` of the start tile (free); ``None``: :func:`default_start` under
            this map's diagonal rule (``auto_start`` is then True).
        heading: start heading, 0..7 counter-clockwise from east (0 = east).
        name: a label used in reports and pictures.
        block_corner_cutting: the diagonal rule used for reachability (see SPEC section 2).

    Raises:
        MapError: no free tile or a bad heading; :class:`StartError` for a start that is not two
            integers, outside the map or on an obstacle.
    """

    obstacles: np.ndarray
    start: tuple[int, int] | None
    heading: int = 0
    name: str = "map"
    block_corner_cutting: bool = field(default=False)
    auto_start: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        obstacles = np.asarray(self.obstacles)
        if obstacles.ndim != 2 or obstacles.shape[0] < 1 or obstacles.shape[1] < 1:
            raise MapError(f"map {self.name!r}: expected a 2-D obstacle mask, got shape {obstacles.shape}")
        obstacles = obstacles.astype(bool, copy=True)
        obstacles.setflags(write=False)
        object.__setattr__(self, "obstacles", obstacles)
        if not (~obstacles).any():
            raise MapError(f"map {self.name!r}: expected at least one free tile, got none")
        if self.start is None:
            object.__setattr__(self, "auto_start", True)
            object.__setattr__(self, "start", default_start(obstacles, bool(self.block_corner_cutting)))
        try:
            start = (int(self.start[0]), int(self.start[1]))
        except (TypeError, ValueError, IndexError) as err:
            raise StartError(f"map {self.name!r}: expected the start as (row, col) integers, got {self.start!r}") \
                from err
        object.__setattr__(self, "start", start)
        h, w = obstacles.shape
        if not (0 <= start[0] < h and 0 <= start[1] < w):
            raise StartError(f"map {self.name!r}: start {start} is outside the {h}x{w} map "
                           f"(expected 0 <= row < {h}, 0 <= col < {w})")
        if obstacles[start]:
            raise StartError(f"map {self.name!r}: start {start} is on an obstacle; expected a free tile")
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
        """A copy of this map with another start (and heading); what it reaches follows the new start.

        Raises:
            StartError: ``start`` is outside the map or on an obstacle.
        """
        return GridMap(self.obstacles, start, self.heading if heading is None else heading,
                       self.name, self.block_corner_cutting)

    def with_rule(self, block_corner_cutting: bool) -> "GridMap":
        """This map under another diagonal rule; a default start is chosen again under it."""
        if bool(block_corner_cutting) == self.block_corner_cutting:
            return self
        return GridMap(self.obstacles, None if self.auto_start else self.start, self.heading, self.name,
                       bool(block_corner_cutting))

    @property
    def reachable_share(self) -> float:
        """Share of the free floor the start can reach (coverage counts only those tiles)."""
        return self.reachable_tiles / self.free_tiles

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
