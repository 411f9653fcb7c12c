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

import numba
import numpy as np

from components.planners.tours.lanes import INF, STEP_UNITS, leg_table_kernel, order_actions_kernel
from components.planners.paths import GridGraph

#: Longest run a kick of the iterated local search moves.
_KICK_RUN = 8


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
def _try_two_opt(order, pos, x, y, cost, first, last, h0, tu, ps, pe, rev, span):  # pragma: no cover - numba
    """Reversals that join ``order[x]`` to ``order[y]`` (x < y); applies the first that helps, returns its gain."""
    for i, j in ((x + 1, y), (x, y - 1)):
        if 1 <= i < j:
            delta = _two_opt_delta(order, i, j, cost, first, last, h0, tu, ps, pe, rev)
            if delta < 0:
                order[i:j + 1] = order[i:j + 1][::-1].copy()
                for k in range(i, j + 1):
                    pos[order[k]] = k
                span[0], span[1], span[2] = i, j, i
                return delta
    return 0


@numba.njit(cache=True)
def _try_or_opt(order, pos, a, b, y, cost, first, last, h0, tu, ps, pe, rev, span):  # pragma: no cover - numba
    """Moves of ``order[a..b]`` next to position ``y`` (either side, either way); applies the first that helps."""
    for p in (y, y - 1):
        if p < 0 or a - 1 <= p <= b or p >= order.shape[0]:
            continue
        for r in range(2):
            delta = _or_opt_delta(order, a, b, p, r, cost, first, last, h0, tu, ps, pe, rev)
            if delta < 0:
                _apply_or_opt(order, a, b, p, r)
                lo, hi = min(a, p + 1), max(b, p)
                for k in range(lo, hi + 1):
                    pos[order[k]] = k
                span[0], span[1], span[2] = lo, hi, (p + 1 + b - a if p < a else p - (b - a))
                return delta
    return 0


@numba.njit(cache=True)
def _improve_at(order, pos, x, cost, first, last, near, h0, tu, max_run, ps, pe, rev, span):  # pragma: no cover
    """The first 2-opt or or-opt move around tile ``x`` that helps, applied; its gain (0: none)."""
    f = order.shape[0]
    px = pos[x]
    for w in near[x]:
        y = pos[w]
        delta = _try_two_opt(order, pos, min(px, y), max(px, y), cost, first, last, h0, tu, ps, pe, rev, span)
        if delta < 0:
            return delta
    for length in range(1, max_run + 1):
        for a in (px, px - length + 1):
            b = a + length - 1
            if a < 1 or b > f - 1:
                continue
            for e in (a, b):
                for w in near[order[e]]:
                    delta = _try_or_opt(order, pos, a, b, pos[w], cost, first, last, h0, tu, ps, pe, rev, span)
                    if delta < 0:
                        return delta
    return 0


@numba.njit(cache=True)
def _local_search(order, pos, cost, first, last, near, h0, tu, max_run, queue, inq, qn, ps, pe, rev, span):
    """Moves around queued tiles until none helps (tiles near a change are queued again); the total gain."""
    f = order.shape[0]
    gain = 0
    while qn > 0:  # pragma: no cover - numba
        qn -= 1
        x = queue[qn]
        inq[x] = False
        delta = _improve_at(order, pos, x, cost, first, last, near, h0, tu, max_run, ps, pe, rev, span)
        if delta >= 0:
            continue
        gain += delta
        for q in (span[0] - 1, span[0], span[2] - 1, span[2], span[1], span[1] + 1, pos[x]):
            if 0 <= q < f and not inq[order[q]]:
                inq[order[q]] = True
                queue[qn] = order[q]
                qn += 1
    return gain


@numba.njit(cache=True)
def improve_order_kernel(order, cost, first, last, near, h0, tu, max_run, kicks, seed):  # pragma: no cover
    """Local search on ``order`` in place, then ``kicks`` rounds of iterated local search; returns the gain.

    A move is tried when one of the legs it makes joins a tile to one of its ``near`` tiles
    (its cheapest legs). A kick swaps two short neighbouring runs of the order (the
    double bridge of the TSP made local), searches around it and keeps the result only
    when the whole order got cheaper.
    """
    f = order.shape[0]
    pos = np.empty(f, dtype=np.int64)
    for k in range(f):
        pos[order[k]] = k
    ps, pe, rev = np.zeros(4, dtype=np.int64), np.zeros(4, dtype=np.int64), np.zeros(4, dtype=np.int64)
    span = np.zeros(3, dtype=np.int64)
    queue = order[::-1].copy()
    inq = np.ones(f, dtype=np.bool_)
    total = _local_search(order, pos, cost, first, last, near, h0, tu, max_run, queue, inq, f, ps, pe, rev, span)
    if f < 6 or kicks <= 0:
        return total
    np.random.seed(seed)
    best = order.copy()
    for _ in range(kicks):
        a = np.random.randint(1, f - 2)
        b = min(a + np.random.randint(1, _KICK_RUN + 1) - 1, f - 3)
        c = min(b + np.random.randint(1, _KICK_RUN + 1), f - 1)
        r = np.random.randint(0, 2)
        gain = _or_opt_delta(order, b + 1, c, a - 1, r, cost, first, last, h0, tu, ps, pe, rev)
        _apply_or_opt(order, b + 1, c, a - 1, r)
        for k in range(a, c + 1):
            pos[order[k]] = k
        qn = 0
        for q in (a - 1, a, a + c - b - 1, a + c - b, c, c + 1):
            if 0 <= q < f and not inq[order[q]]:
                inq[order[q]] = True
                queue[qn] = order[q]
                qn += 1
        gain += _local_search(order, pos, cost, first, last, near, h0, tu, max_run, queue, inq, qn, ps, pe, rev, span)
        if gain < 0:
            best[:] = order
            total += gain
        else:
            order[:] = best
            for k in range(f):
                pos[order[k]] = k
    return total


def improve_order(graph: GridGraph, tiles: np.ndarray, order: np.ndarray, heading: int, turn_units: int,
                  max_run: int = 3, n_near: int = 10, kicks: int = 0, seed: int = 1,
                  legs: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, list[int]]:
    """``order`` (indices into flat ``tiles``, the start first) improved, and the actions that follow it.

    Args:
        graph: the room's graph.
        tiles: flat indices of the tiles to visit.
        order: a permutation of ``range(len(tiles))`` beginning with the start tile's index.
        heading: the robot's heading at the start.
        turn_units: length units a 45-degree turn costs.
        max_run: longest run or-opt moves (0: 2-opt only).
        n_near: how many cheapest legs of each tile a move may make (its candidate list).
        kicks: rounds of iterated local search after the first local optimum (0: none).
        seed: seed of the kicks.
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
        improve_order_kernel(work, *legs, near, np.int64(heading), np.int64(turn_units), max_run, kicks, seed)
    actions = order_actions_kernel(graph.table, STEP_UNITS, np.int64(turn_units), tiles, work)
    return work, [int(a) for a in actions]
