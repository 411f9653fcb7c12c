"""Shortest paths on the tile grid under the env's move rules (SPEC section 2).

A :class:`GridGraph` holds one map's static move table (which tile each of the 8
actions leads to from every tile, with the env's diagonal rule); the searches run in
numba on it:

- :meth:`GridGraph.plan` finds, from a ``(tile, heading)`` state, the shortest path to
  the nearest tile of a target set. Path length is measured in metres (0.5 straight,
  0.5 * sqrt(2) diagonal, what the env reports as distance); among paths of equal
  length the one with the fewest 45-degree turns wins, the first turn from the current
  heading included. It is a Dijkstra over ``(tile, heading)`` states with the
  lexicographic cost ``(metres, turns)``, folded into one integer.
- :meth:`GridGraph.pair_distances` gives path lengths between every pair of a set of
  tiles (the tour solver's matrix).

Lengths are integers in units of :data:`STRAIGHT_UNITS` per straight move and
:data:`DIAGONAL_UNITS` per diagonal move (1e-4 tile precision; two different move
mixes can only tie after thousands of diagonal moves).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field

import numba
import numpy as np

from components.env.constants import DELTAS, N_HEADINGS, OBSTACLE, TILE_SIZE_M

#: Integer length of a straight and a diagonal move (10000 per tile side).
STRAIGHT_UNITS: int = 10000
DIAGONAL_UNITS: int = 14142
#: Metres per length unit.
METRES_PER_UNIT: float = TILE_SIZE_M / STRAIGHT_UNITS

_DELTAS = np.array(DELTAS, dtype=np.int64)
_STEP_UNITS = np.array([DIAGONAL_UNITS if a % 2 else STRAIGHT_UNITS for a in range(N_HEADINGS)],
                       dtype=np.int64)
_INF = np.iinfo(np.int64).max


def move_table(obstacles: np.ndarray, block_corner_cutting: bool = False) -> np.ndarray:
    """Where each action leads: int64 ``[H * W, 8]``, the flat target tile or -1 when blocked.

    Args:
        obstacles: bool ``[H, W]``; outside the map is wall.
        block_corner_cutting: also block a diagonal move past an obstacle side tile.

    Raises:
        ValueError: ``obstacles`` is not a 2-D array.
    """
    obstacles = np.asarray(obstacles, dtype=bool)
    if obstacles.ndim != 2:
        raise ValueError(f"obstacles: expected a 2-D bool array, got shape {obstacles.shape}")
    h, w = obstacles.shape
    padded = np.ones((h + 2, w + 2), dtype=bool)
    padded[1:-1, 1:-1] = obstacles
    rows, cols = np.meshgrid(np.arange(h), np.arange(w), indexing="ij")
    table = np.full((h, w, N_HEADINGS), -1, dtype=np.int64)
    for a, (dr, dc) in enumerate(DELTAS):
        ok = ~obstacles & ~padded[1 + dr:h + 1 + dr, 1 + dc:w + 1 + dc]
        if block_corner_cutting and dr != 0 and dc != 0:
            ok &= ~padded[1:h + 1, 1 + dc:w + 1 + dc] & ~padded[1 + dr:h + 1 + dr, 1:w + 1]
        table[..., a] = np.where(ok, (rows + dr) * w + (cols + dc), -1)
    return table.reshape(h * w, N_HEADINGS)


@numba.njit(cache=True)
def actions_back(prev, found, s0):  # pragma: no cover - numba
    """The actions of the search path from state ``s0`` to state ``found`` (-1: none), read back along ``prev``.

    States are ``tile * 8 + heading``, and a state's heading is the action that entered it.
    """
    count = 0
    s = found
    while s >= 0 and s != s0:
        count += 1
        s = prev[s]
    out = np.empty(count, dtype=np.int64)
    s = found
    for k in range(count - 1, -1, -1):
        out[k] = s % 8
        s = prev[s]
    return out


@numba.njit(cache=True)
def finish_search(dist, prev, touched, n_touched, found, s0, inf):  # pragma: no cover - numba
    """The path's actions (:func:`actions_back`), after restoring the scratch the search touched.

    ``dist`` back to ``inf`` (the caller's "unreached") and ``prev`` to -1 at the first
    ``n_touched`` states of ``touched``.
    """
    out = actions_back(prev, found, s0)
    for k in range(n_touched):
        dist[touched[k]] = inf
        prev[touched[k]] = -1
    return out


@numba.njit(cache=True)
def _plan_kernel(table, step_units, target, src, heading, turn_scale, dist, prev, touched):  # pragma: no cover
    """Lexicographic (length, turns) Dijkstra over (tile, heading); actions to the nearest target.

    ``dist`` (all ``_INF``), ``prev`` (all -1) and ``touched`` are scratch arrays of one entry
    a state, kept by the caller: only the states the search reaches are written, and they
    are restored before returning, so a search that stops near its start costs what it
    explored, not the size of the map.
    """
    n_touched = 0
    s0 = src * 8 + heading
    dist[s0] = 0
    touched[n_touched] = s0
    n_touched += 1
    heap = [(np.int64(0), np.int64(s0))]
    found = -1
    while len(heap) > 0:
        d, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        u = s // 8
        if target[u] and u != src:
            found = s
            break
        h = s % 8
        for a in range(8):
            v = table[u, a]
            if v < 0:
                continue
            t = abs(a - h)
            t = min(t, 8 - t)
            nd = d + step_units[a] * turn_scale + t
            ns = v * 8 + a
            if nd < dist[ns]:
                if dist[ns] == _INF:
                    touched[n_touched] = ns
                    n_touched += 1
                dist[ns] = nd
                prev[ns] = s
                heapq.heappush(heap, (nd, np.int64(ns)))
    return finish_search(dist, prev, touched, n_touched, found, s0, _INF)


@numba.njit(cache=True)
def _pair_kernel(table, step_units, tiles):  # pragma: no cover - numba
    """Path lengths between every pair of ``tiles`` (flat indices); -1 where unreachable."""
    n_tiles = table.shape[0]
    f = tiles.shape[0]
    out = np.empty((f, f), dtype=np.int64)
    for i in range(f):
        dist = np.full(n_tiles, _INF, dtype=np.int64)
        dist[tiles[i]] = 0
        heap = [(np.int64(0), np.int64(tiles[i]))]
        while len(heap) > 0:
            d, u = heapq.heappop(heap)
            if d > dist[u]:
                continue
            for a in range(8):
                v = table[u, a]
                if v < 0:
                    continue
                nd = d + step_units[a]
                if nd < dist[v]:
                    dist[v] = nd
                    heapq.heappush(heap, (nd, np.int64(v)))
        for j in range(f):
            dj = dist[tiles[j]]
            out[i, j] = -1 if dj == _INF else dj
    return out


@dataclass(frozen=True, eq=False)
class GridGraph:
    """One map's move table and searches on it.

    Args:
        obstacles: bool ``[H, W]`` (read-only copy kept).
        block_corner_cutting: the env's diagonal rule.
    """

    obstacles: np.ndarray
    block_corner_cutting: bool = False
    table: np.ndarray = field(init=False, repr=False)
    #: Idle scratch sets of :meth:`plan` (``dist``, ``prev``, ``touched``, one entry a
    #: (tile, heading) state), made on first use and reused: a fresh set a call cost
    #: ``O(map area)`` a step, so a greedy episode cost ``O(area^2)``.
    _scratch: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(init=False, repr=False,
                                                                      default_factory=list)

    def __post_init__(self) -> None:
        obstacles = np.array(self.obstacles, dtype=bool)
        obstacles.setflags(write=False)
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "table", move_table(obstacles, self.block_corner_cutting))

    @classmethod
    def from_grid(cls, grid: np.ndarray, block_corner_cutting: bool = False) -> "GridGraph":
        """The graph of an env grid (int8 ``[H, W]``, obstacle code 2)."""
        return cls(np.asarray(grid) == OBSTACLE, block_corner_cutting)

    @property
    def shape(self) -> tuple[int, int]:
        return (int(self.obstacles.shape[0]), int(self.obstacles.shape[1]))

    def flat(self, tile: tuple[int, int]) -> int:
        """Flat index of ``(row, col)``."""
        return int(tile[0]) * self.shape[1] + int(tile[1])

    def tile(self, flat: int) -> tuple[int, int]:
        """``(row, col)`` of a flat index."""
        return divmod(int(flat), self.shape[1])

    def step(self, flat: int, action: int) -> int:
        """The flat tile reached by ``action`` from ``flat``, or -1 when the move is blocked."""
        return int(self.table[flat, action])

    def plan(self, targets: np.ndarray, start: tuple[int, int], heading: int) -> list[int]:
        """Actions of the shortest path from ``(start, heading)`` to the nearest target tile.

        Args:
            targets: bool ``[H, W]`` or ``[H * W]``; True for the tiles to reach (the start
                tile itself never counts).
            start: ``(row, col)``.
            heading: 0..7.

        Returns:
            The actions, first first; empty when no target can be reached.
        """
        mask = np.ascontiguousarray(np.asarray(targets, dtype=bool).reshape(-1))
        if mask.shape[0] != self.table.shape[0]:
            raise ValueError(f"targets: expected {self.table.shape[0]} tiles, got {mask.shape[0]}")
        turn_scale = 4 * self.table.shape[0] + 1
        # A set in use (another thread, or an interrupted call) is never shared: take an idle
        # one or make one, and give it back only after a search that restored it.
        scratch = self._scratch.pop() if self._scratch else self._new_scratch()
        out = _plan_kernel(self.table, _STEP_UNITS, mask, self.flat(start), int(heading), turn_scale, *scratch)
        self._scratch.append(scratch)
        return [int(a) for a in out]

    def _new_scratch(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n_states = self.table.shape[0] * N_HEADINGS
        return (np.full(n_states, _INF, dtype=np.int64), np.full(n_states, -1, dtype=np.int64),
                np.empty(n_states, dtype=np.int64))

    def plan_to(self, target: tuple[int, int], start: tuple[int, int], heading: int) -> list[int]:
        """Actions of the shortest path (fewest turns among them) to one ``target`` tile."""
        src, dst = self.flat(start), self.flat(target)
        if src == dst:
            return []
        for a in range(N_HEADINGS):  # a neighbour: the direct move is the unique shortest path
            if self.table[src, a] == dst:
                return [a]
        mask = np.zeros(self.table.shape[0], dtype=bool)
        mask[dst] = True
        return self.plan(mask, start, heading)

    def reachable_from(self, start: tuple[int, int]) -> np.ndarray:
        """Flat indices (ascending) of the tiles reachable from ``start``, start included.

        Raises:
            ValueError: ``start`` is outside the map or an obstacle.
        """
        h, w = self.shape
        if not (0 <= start[0] < h and 0 <= start[1] < w) or self.obstacles[start[0], start[1]]:
            raise ValueError(f"start: expected a free tile of the {h}x{w} map, got {tuple(start)}")
        seen = np.zeros(h * w, dtype=bool)
        src = self.flat(start)
        seen[src] = True
        stack = [src]
        while stack:
            for v in self.table[stack.pop()]:
                if v >= 0 and not seen[v]:
                    seen[v] = True
                    stack.append(int(v))
        return np.flatnonzero(seen)

    def pair_distances(self, tiles: np.ndarray, step_units: np.ndarray | None = None) -> np.ndarray:
        """Path lengths between every pair of flat ``tiles``: int64 ``[F, F]``, -1 unreachable.

        Args:
            tiles: flat tile indices.
            step_units: int64 ``[8]``, the length of a move in each action; default the
                true lengths (:data:`STRAIGHT_UNITS`, :data:`DIAGONAL_UNITS`).
        """
        tiles = np.ascontiguousarray(np.asarray(tiles, dtype=np.int64).reshape(-1))
        units = _STEP_UNITS if step_units is None else np.ascontiguousarray(step_units, dtype=np.int64)
        if units.shape != (N_HEADINGS,) or (units <= 0).any():
            raise ValueError(f"step_units: expected 8 positive integers, got {units.tolist()}")
        return _pair_kernel(self.table, units, tiles)


def units_to_metres(units: int | np.ndarray) -> float | np.ndarray:
    """Path length units to metres."""
    return units * METRES_PER_UNIT
