"""Tile orders improved by 2-opt and or-opt on the exact cleaning time of the followed path.

A tile order (each reachable tile once, the start first) is followed leg by leg, each leg a
fixed path between two tiles: the cheapest in time-priced length units (a move its length,
a 45-degree turn ``turn_units``) when it may leave in any direction. What the order costs
is then exact: the legs' own lengths and inner turns, plus the turn at every tile between
the last move of the leg that arrives and the first move of the leg that leaves (the first
one from the start heading). That is the cleaning time ``distance / speed + rotations *
turn_s`` of the followed path, in length units.

The leg from ``j`` to ``i`` is always the leg from ``i`` to ``j`` walked backwards (same
length, same inner turns, first and last moves reversed), so reversing a run of tiles
changes the cost only where the run meets the rest, and every move of the local search
below is scored in constant time:

- 2-opt: reverse a run of tiles;
- or-opt: move a run of 1-3 tiles elsewhere, forwards or backwards.

Both are tried, first improvement, until neither helps (or ``max_passes``). The kernels
run in numba.
"""

from __future__ import annotations

import heapq

import numba
import numpy as np

from components.planners.lanes import INF, STEP_UNITS
from components.planners.paths import GridGraph


@numba.njit(cache=True)
def _free_start_dijkstra(table, step_units, turn_units, src, dist, prev):  # pragma: no cover - numba
    """Time-priced Dijkstra over (tile, heading) from tile ``src`` facing any way (the first move is free)."""
    dist[:] = INF
    prev[:] = -1
    heap = []
    for h in range(8):
        dist[src * 8 + h] = 0
        heap.append((np.int64(0), np.int64(src * 8 + h)))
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
def _turn(a, b):  # pragma: no cover - numba
    t = abs(a - b)
    return min(t, 8 - t)


@numba.njit(cache=True)
def _node(order, ps, pe, rev, k, idx):  # pragma: no cover - numba
    """The ``idx``-th node (0-based, negative from the end) of piece ``k`` in its orientation."""
    n = pe[k] - ps[k] + 1
    if idx < 0:
        idx += n
    return order[pe[k] - idx] if rev[k] else order[ps[k] + idx]


@numba.njit(cache=True)
def _turn_at(pred, x, succ, cost, first, last, h0, turn_units):  # pragma: no cover - numba
    if succ < 0:
        return 0
    into = h0 if pred < 0 else last[pred, x]
    return turn_units * _turn(into, first[x, succ])


@numba.njit(cache=True)
def pieces_cost(order, ps, pe, rev, cost, first, last, h0, turn_units):  # pragma: no cover - numba
    """The part of a path's cost that depends on how its pieces are joined.

    The path is the pieces ``(ps[k]..pe[k] of order, reversed when rev[k])`` in turn; what
    is counted: the legs between pieces and the turns at each piece's first and last tile.
    """
    total = 0
    m = ps.shape[0]
    for k in range(m):
        n = pe[k] - ps[k] + 1
        x0 = _node(order, ps, pe, rev, k, 0)
        xl = _node(order, ps, pe, rev, k, -1)
        pred = _node(order, ps, pe, rev, k - 1, -1) if k > 0 else -1
        succ = _node(order, ps, pe, rev, k + 1, 0) if k + 1 < m else -1
        if k + 1 < m:
            total += cost[xl, succ]
        if n == 1:
            total += _turn_at(pred, x0, succ, cost, first, last, h0, turn_units)
            continue
        total += _turn_at(pred, x0, _node(order, ps, pe, rev, k, 1), cost, first, last, h0, turn_units)
        total += _turn_at(_node(order, ps, pe, rev, k, -2), xl, succ, cost, first, last, h0, turn_units)
    return total


@numba.njit(cache=True)
def order_cost(order, cost, first, last, h0, turn_units):  # pragma: no cover - numba
    """The whole cost of following ``order`` from heading ``h0``."""
    total = 0
    for k in range(order.shape[0] - 1):
        total += cost[order[k], order[k + 1]]
        pred = order[k - 1] if k > 0 else -1
        total += _turn_at(pred, order[k], order[k + 1], cost, first, last, h0, turn_units)
    return total


@numba.njit(cache=True)
def _set(ps, pe, rev, k, s, e, r):  # pragma: no cover - numba
    ps[k], pe[k], rev[k] = s, e, r


@numba.njit(cache=True)
def _two_opt_delta(order, i, j, cost, first, last, h0, tu, ps, pe, rev):  # pragma: no cover - numba
    f = order.shape[0]
    m = 3 if j < f - 1 else 2
    _set(ps, pe, rev, 0, 0, i - 1, 0)
    _set(ps, pe, rev, 1, i, j, 0)
    _set(ps, pe, rev, 2, j + 1, f - 1, 0)
    old = pieces_cost(order, ps[:m], pe[:m], rev[:m], cost, first, last, h0, tu)
    rev[1] = 1
    return pieces_cost(order, ps[:m], pe[:m], rev[:m], cost, first, last, h0, tu) - old


@numba.njit(cache=True)
def _or_opt_delta(order, a, b, p, r, cost, first, last, h0, tu, ps, pe, rev):  # pragma: no cover - numba
    """Cost change of moving ``order[a..b]`` (reversed when ``r``) to after position ``p``."""
    f = order.shape[0]
    if p < a:  # pieces [0..p] [p+1..a-1] [a..b] [b+1..]: the run goes second
        _set(ps, pe, rev, 0, 0, p, 0)
        _set(ps, pe, rev, 1, p + 1, a - 1, 0)
        _set(ps, pe, rev, 2, a, b, 0)
        _set(ps, pe, rev, 3, b + 1, f - 1, 0)
        m = 4 if b < f - 1 else 3
        old = pieces_cost(order, ps[:m], pe[:m], rev[:m], cost, first, last, h0, tu)
        _set(ps, pe, rev, 1, a, b, r)
        _set(ps, pe, rev, 2, p + 1, a - 1, 0)
    else:  # pieces [0..a-1] [a..b] [b+1..p] [p+1..]: the run goes third
        _set(ps, pe, rev, 0, 0, a - 1, 0)
        _set(ps, pe, rev, 1, a, b, 0)
        _set(ps, pe, rev, 2, b + 1, p, 0)
        _set(ps, pe, rev, 3, p + 1, f - 1, 0)
        m = 4 if p < f - 1 else 3
        old = pieces_cost(order, ps[:m], pe[:m], rev[:m], cost, first, last, h0, tu)
        _set(ps, pe, rev, 1, b + 1, p, 0)
        _set(ps, pe, rev, 2, a, b, r)
    return pieces_cost(order, ps[:m], pe[:m], rev[:m], cost, first, last, h0, tu) - old


@numba.njit(cache=True)
def _apply_or_opt(order, a, b, p, r):  # pragma: no cover - numba
    run = order[a:b + 1].copy()
    if r:
        run = run[::-1].copy()
    if p < a:
        order[p + 1 + (b - a + 1):b + 1] = order[p + 1:a].copy()
        order[p + 1:p + 1 + (b - a + 1)] = run
    else:
        order[a:a + (p - b)] = order[b + 1:p + 1].copy()
        order[p - (b - a):p + 1] = run


@numba.njit(cache=True)
def _reverse(order, pos, i, j):  # pragma: no cover - numba
    order[i:j + 1] = order[i:j + 1][::-1].copy()
    for k in range(i, j + 1):
        pos[order[k]] = k


@numba.njit(cache=True)
def _try_two_opt(order, pos, x, y, cost, first, last, h0, tu, ps, pe, rev):  # pragma: no cover - numba
    """Reversals that join ``order[x]`` to ``order[y]`` (x < y); applies the first that helps."""
    for i, j in ((x + 1, y), (x, y - 1)):
        if 1 <= i < j and _two_opt_delta(order, i, j, cost, first, last, h0, tu, ps, pe, rev) < 0:
            _reverse(order, pos, i, j)
            return True
    return False


@numba.njit(cache=True)
def _try_or_opt(order, pos, a, b, y, cost, first, last, h0, tu, ps, pe, rev):  # pragma: no cover - numba
    """Moves of ``order[a..b]`` next to position ``y`` (either side, either way); applies the first that helps."""
    for p in (y, y - 1):
        if p < 0 or a - 1 <= p <= b or p >= order.shape[0]:
            continue
        for r in range(2):
            if _or_opt_delta(order, a, b, p, r, cost, first, last, h0, tu, ps, pe, rev) < 0:
                _apply_or_opt(order, a, b, p, r)
                for k in range(min(a, p + 1), max(b, p) + 1):
                    pos[order[k]] = k
                return True
    return False


@numba.njit(cache=True)
def improve_order_kernel(order, cost, first, last, near, h0, tu, max_passes, max_run):  # pragma: no cover
    """2-opt and or-opt on ``order`` in place, trying only moves that make a leg to a ``near`` tile.

    ``near[t]`` lists the tiles with the cheapest legs from ``t``; a move is tried when one of
    the legs it makes joins a tile to one of them. Returns the passes made.
    """
    f = order.shape[0]
    pos = np.empty(f, dtype=np.int64)
    for k in range(f):
        pos[order[k]] = k
    ps = np.zeros(4, dtype=np.int64)
    pe = np.zeros(4, dtype=np.int64)
    rev = np.zeros(4, dtype=np.int64)
    passes = 0
    improved = True
    while improved and passes < max_passes:
        improved = False
        passes += 1
        for x in range(f):
            for w in near[order[x]]:
                y = pos[w]
                if _try_two_opt(order, pos, min(x, y), max(x, y), cost, first, last, h0, tu, ps, pe, rev):
                    improved = True
        for length in range(1, max_run + 1):
            for a in range(1, f - length + 1):
                b = a + length - 1
                for e in (a, b):
                    for w in near[order[e]]:
                        if _try_or_opt(order, pos, a, b, pos[w], cost, first, last, h0, tu, ps, pe, rev):
                            improved = True
                            break
    return passes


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


def improve_order(graph: GridGraph, tiles: np.ndarray, order: np.ndarray, heading: int, turn_units: int,
                  max_passes: int = 50, max_run: int = 3, n_near: int = 10,
                  legs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, list[int]]:
    """``order`` (indices into flat ``tiles``, the start first) improved, and the actions that follow it.

    Args:
        graph: the room's graph.
        tiles: flat indices of the tiles to visit.
        order: a permutation of ``range(len(tiles))`` beginning with the start tile's index.
        heading: the robot's heading at the start.
        turn_units: length units a 45-degree turn costs.
        max_passes: passes of 2-opt and or-opt at most.
        max_run: longest run or-opt moves.
        n_near: how many cheapest legs of each tile a move may make (its candidate list).
        legs: the leg table of ``tiles`` (:func:`leg_table_kernel`), made when not given.
    """
    tiles = np.ascontiguousarray(tiles, dtype=np.int64)
    if legs is None:
        legs = leg_table_kernel(graph.table, STEP_UNITS, np.int64(turn_units), tiles)
    work = np.array(order, dtype=np.int64)
    if work.shape[0] > 2:
        cost = legs[0] + np.diag(np.full(len(tiles), INF, dtype=np.int64))  # never a leg to itself
        k = min(n_near, len(tiles) - 1)
        near = np.ascontiguousarray(np.argsort(cost, axis=1, kind="stable")[:, :k], dtype=np.int64)
        improve_order_kernel(work, *legs, near, np.int64(heading), np.int64(turn_units), max_passes, max_run)
    actions = order_actions_kernel(graph.table, STEP_UNITS, np.int64(turn_units), tiles, work)
    return work, [int(a) for a in actions]
