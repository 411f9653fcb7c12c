"""Straight lanes of a room and paths between robot poses priced in cleaning time.

The lane tour (:mod:`components.planners.tours.lane_tour`) covers a room lane by lane. This
module holds its two building blocks:

- :func:`decompose_lanes` splits the reachable tiles into straight *lanes*: maximal runs
  of at least two tiles along one axis first, then runs along the other axis of what is
  left (a corridor across the first axis becomes one lane instead of a row of one-tile
  lanes), then single tiles;
- time-priced searches over ``(tile, heading)`` states: a move costs its length and a
  45-degree turn costs ``turn_units`` length units, so the cheapest path is the one of
  least cleaning time ``distance / speed + rotations * turn_s`` (exactly, not as a
  tie-break as in :meth:`~components.planners.paths.GridGraph.plan`).

- the leg table of the exact local search (:mod:`components.planners.tours.turn_opt`): the
  cheapest path between every two tiles leaving in any direction, each leg back the same
  path reversed, and the actions that walk an order's legs (:func:`order_actions_kernel`,
  :func:`refollow`).

A *pose target* is a tile with a cost per arrival heading (``add[8]``): reaching a lane's
first tile facing ``h`` and then moving along the lane in direction ``d`` costs the turn
from ``h`` to ``d`` on top of the path, so the search picks the arrival that makes the
whole lane cheapest. A robot never turns on the spot here (a turn is always part of a
move), so no planned action is ever blocked.
"""

from __future__ import annotations

import heapq

import numba
import numpy as np

from components.env.constants import CLEAN, DIRTY, N_HEADINGS
from components.planners.paths import DIAGONAL_UNITS, METRES_PER_UNIT, STRAIGHT_UNITS, GridGraph, actions_back

#: Length units of each action's move (straight 10000, diagonal 14142: a tile is 10000).
STEP_UNITS = np.array([DIAGONAL_UNITS if a % 2 else STRAIGHT_UNITS for a in range(N_HEADINGS)], dtype=np.int64)
#: Cost of a state that cannot be reached.
INF = np.iinfo(np.int64).max // 4
#: A lane's direction along each axis: rows run east (0), columns south (6); reversed: +4.
AXIS_DIRECTION = (0, 6)
#: Axis of a one-tile lane (it has no direction of its own).
SINGLE = -1

Tile = tuple[int, int]


def turn_cost_units(speed_mps: float, turn_s: float) -> int:
    """The length units a 45-degree turn is worth: ``turn_s * speed`` metres, in path units.

    Raises:
        ValueError: a speed that is not positive or a negative turn time.
    """
    if not speed_mps > 0:
        raise ValueError(f"speed_mps: expected a positive speed, got {speed_mps!r}")
    if not turn_s >= 0:
        raise ValueError(f"turn_s: expected a non-negative time, got {turn_s!r}")
    return int(round(turn_s * speed_mps / METRES_PER_UNIT))


def _runs(free: np.ndarray, axis: int, min_len: int) -> list[tuple[Tile, ...]]:
    """Maximal runs of ``free`` tiles along ``axis`` (0: rows, 1: columns), at least ``min_len`` long."""
    view = free if axis == 0 else free.T
    out: list[tuple[Tile, ...]] = []
    for i, line in enumerate(view):
        j = 0
        while j < line.shape[0]:
            if not line[j]:
                j += 1
                continue
            k = j
            while k < line.shape[0] and line[k]:
                k += 1
            if k - j >= min_len:
                out.append(tuple((i, c) if axis == 0 else (c, i) for c in range(j, k)))
            j = k
    return out


def decompose_lanes(free: np.ndarray, first_axis: int) -> list[tuple[int, tuple[Tile, ...]]]:
    """The lanes ``(axis, tiles)`` that partition the ``free`` tiles (tiles east- or southwards).

    Args:
        free: bool ``[H, W]``, the tiles to cover.
        first_axis: 0 to take row runs first, 1 for column runs first.

    Returns:
        Runs of 2+ tiles along ``first_axis``, then runs of 2+ of the rest along the other
        axis, then the remaining tiles as one-tile lanes of axis :data:`SINGLE`.

    Raises:
        ValueError: ``first_axis`` not 0 or 1, or ``free`` not 2-D.
    """
    if first_axis not in (0, 1):
        raise ValueError(f"first_axis: expected 0 (rows) or 1 (columns), got {first_axis!r}")
    left = np.array(free, dtype=bool)
    if left.ndim != 2:
        raise ValueError(f"free: expected a 2-D bool array, got shape {left.shape}")
    lanes: list[tuple[int, tuple[Tile, ...]]] = []
    for axis in (first_axis, 1 - first_axis):
        for run in _runs(left, axis, 2):
            lanes.append((axis, run))
            for t in run:
                left[t] = False
    lanes.extend((SINGLE, ((int(r), int(c)),)) for r, c in np.argwhere(left))
    return lanes


@numba.njit(cache=True)
def _dijkstra_states(table, step_units, turn_units, starts, dist, prev):  # pragma: no cover - numba
    """Time-priced Dijkstra over (tile, heading) states, every state of ``starts`` at cost 0;
    fills ``dist`` and ``prev``."""
    dist[:] = INF
    prev[:] = -1
    heap = [(np.int64(0), np.int64(starts[0]))]  # typed by its first entry
    dist[starts[0]] = 0
    for i in range(1, len(starts)):
        dist[starts[i]] = 0
        heap.append((np.int64(0), np.int64(starts[i])))
    heapq.heapify(heap)
    while len(heap) > 0:
        d, s = heapq.heappop(heap)
        if d > dist[s]:
            continue
        u = s // 8
        h = s % 8
        for a in range(8):
            v = table[u, a]
            if v < 0:
                continue
            t = abs(a - h)
            t = min(t, 8 - t)
            nd = d + step_units[a] + turn_units * t
            ns = v * 8 + a
            if nd < dist[ns]:
                dist[ns] = nd
                prev[ns] = s
                heapq.heappush(heap, (nd, np.int64(ns)))


@numba.njit(cache=True)
def _dijkstra(table, step_units, turn_units, src_state, dist, prev):  # pragma: no cover - numba
    """Time-priced Dijkstra over (tile, heading) states from ``src_state``; fills ``dist``, ``prev``."""
    _dijkstra_states(table, step_units, turn_units, np.array([src_state], dtype=np.int64), dist, prev)


@numba.njit(cache=True)
def cost_matrix_kernel(table, step_units, turn_units, sources, entry_tile, entry_add):  # pragma: no cover
    """Cheapest cost from each source state to each pose target: int64 ``[S, T]`` (``INF``: unreachable).

    ``entry_add[j, h]`` is target ``j``'s extra cost when its tile ``entry_tile[j]`` is
    reached facing ``h`` (``INF`` rules that arrival out).
    """
    n_states = table.shape[0] * 8
    dist = np.empty(n_states, dtype=np.int64)
    prev = np.empty(n_states, dtype=np.int64)
    out = np.full((sources.shape[0], entry_tile.shape[0]), INF, dtype=np.int64)
    for i in range(sources.shape[0]):
        _dijkstra(table, step_units, turn_units, sources[i], dist, prev)
        for j in range(entry_tile.shape[0]):
            best = INF
            for h in range(8):
                d = dist[entry_tile[j] * 8 + h]
                if d < INF and entry_add[j, h] < INF and d + entry_add[j, h] < best:
                    best = d + entry_add[j, h]
            out[i, j] = best
    return out


@numba.njit(cache=True)
def leg_kernel(table, step_units, turn_units, src_state, tile, add):  # pragma: no cover - numba
    """Actions of the cheapest path from ``src_state`` to ``tile`` (arrival heading priced by ``add``)."""
    n_states = table.shape[0] * 8
    dist = np.empty(n_states, dtype=np.int64)
    prev = np.empty(n_states, dtype=np.int64)
    _dijkstra(table, step_units, turn_units, src_state, dist, prev)
    best, found = INF, -1
    for h in range(8):
        d = dist[tile * 8 + h]
        if d < INF and add[h] < INF and d + add[h] < best:
            best, found = d + add[h], tile * 8 + h
    return actions_back(prev, found, src_state)


def turn_add(direction: int, turn_units: int) -> np.ndarray:
    """``add[8]`` of a lane entered to move in ``direction``: the turn from each arrival heading."""
    t = np.abs(np.arange(N_HEADINGS) - direction) % N_HEADINGS
    return np.minimum(t, N_HEADINGS - t).astype(np.int64) * turn_units


def arrival_add(heading: int) -> np.ndarray:
    """``add[8]`` of a one-tile lane that must be reached facing ``heading`` (the rest ruled out)."""
    add = np.full(N_HEADINGS, INF, dtype=np.int64)
    add[heading] = 0
    return add


@numba.njit(cache=True)
def _free_start_dijkstra(table, step_units, turn_units, src, dist, prev):  # pragma: no cover - numba
    """Time-priced Dijkstra over (tile, heading) from tile ``src`` facing any way (the first move is free)."""
    _dijkstra_states(table, step_units, turn_units, src * 8 + np.arange(8, dtype=np.int64), dist, prev)


@numba.njit(cache=True)
def _best_arrival(dist, tile):  # pragma: no cover - numba
    best, found = INF, -1
    for h in range(8):
        if dist[tile * 8 + h] < best:
            best, found = dist[tile * 8 + h], tile * 8 + h
    return found


@numba.njit(cache=True)
def leg_table_kernel(table, step_units, turn_units, tiles):  # pragma: no cover - numba
    """Cost ``[F, F]``, first move ``[F, F]`` and last move ``[F, F]`` of every leg (reverse-consistent)."""
    f = tiles.shape[0]
    n_states = table.shape[0] * 8
    dist = np.empty(n_states, dtype=np.int64)
    prev = np.empty(n_states, dtype=np.int64)
    cost = np.zeros((f, f), dtype=np.int64)
    first = np.zeros((f, f), dtype=np.int8)
    last = np.zeros((f, f), dtype=np.int8)
    for i in range(f):
        _free_start_dijkstra(table, step_units, turn_units, tiles[i], dist, prev)
        for j in range(i + 1, f):
            s = _best_arrival(dist, tiles[j])
            cost[i, j] = cost[j, i] = dist[s]
            last[i, j] = s % 8
            while prev[s] >= 0 and prev[s] // 8 != tiles[i]:
                s = prev[s]
            first[i, j] = s % 8
            first[j, i] = (last[i, j] + 4) % 8
            last[j, i] = (first[i, j] + 4) % 8
    return cost, first, last


@numba.njit(cache=True)
def _leg_forward(table, step_units, turn_units, src, dst, dist, prev):  # pragma: no cover - numba
    _free_start_dijkstra(table, step_units, turn_units, src, dist, prev)
    s = _best_arrival(dist, dst)
    count = 0
    t = s
    while prev[t] >= 0:
        count += 1
        t = prev[t]
    out = np.empty(count, dtype=np.int64)
    for k in range(count - 1, -1, -1):
        out[k] = s % 8
        s = prev[s]
    return out


@numba.njit(cache=True)
def order_actions_kernel(table, step_units, turn_units, tiles, order):  # pragma: no cover - numba
    """The actions that walk the legs of ``order`` (indices into ``tiles``), as the leg table has them."""
    n_states = table.shape[0] * 8
    dist = np.empty(n_states, dtype=np.int64)
    prev = np.empty(n_states, dtype=np.int64)
    out = []
    for k in range(order.shape[0] - 1):
        i, j = order[k], order[k + 1]
        direct = -1
        for a in range(8):
            if table[tiles[i], a] == tiles[j]:
                direct = a
        if direct >= 0:
            out.append(np.int64(direct))
            continue
        lo, hi = min(i, j), max(i, j)
        leg = _leg_forward(table, step_units, turn_units, tiles[lo], tiles[hi], dist, prev)
        if i < j:
            for a in leg:
                out.append(a)
        else:
            for q in range(leg.shape[0] - 1, -1, -1):
                out.append((leg[q] + 4) % 8)
    return np.array(out, dtype=np.int64)


def refollow(graph: GridGraph, grid: np.ndarray, state: tuple[int, int, int], tiles: np.ndarray, order: np.ndarray,
             first: np.ndarray, turn_units: int) -> list[int]:
    """Actions that visit ``order``'s tiles, skipping those already clean, each leg fitted to its ends.

    Where the leg table fixes one path a leg whatever the robot's heading, this plans every
    leg that is not a single move from the robot's actual state, with the turn into the
    next leg's first move priced at the arrival (:func:`~components.planners.tours.lanes.leg_kernel`).
    """
    work = np.array(grid, copy=True)
    work[state[0], state[1]] = CLEAN
    s = graph.flat(state[:2]) * 8 + state[2]
    todo = [int(k) for k in order[1:]]
    actions: list[int] = []
    for n, k in enumerate(todo):
        if work.reshape(-1)[tiles[k]] != DIRTY:
            continue
        nxt = next((m for m in todo[n + 1:] if work.reshape(-1)[tiles[m]] == DIRTY and m != k), -1)
        add = np.zeros(8, dtype=np.int64) if nxt < 0 else turn_add(int(first[k, nxt]), turn_units)
        leg = [int(a) for a in leg_kernel(graph.table, STEP_UNITS, np.int64(turn_units), np.int64(s),
                                          np.int64(tiles[k]), add)]
        for a in leg:
            t = graph.step(s // 8, a)
            s = t * 8 + a
            work.reshape(-1)[t] = CLEAN
        actions.extend(leg)
    return actions
