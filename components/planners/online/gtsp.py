"""A fast generalised TSP heuristic for the lane order: nearest neighbour, then or-opt and node choice.

The replanning lane tour solves a generalised TSP (one node of each cluster, an open path
from the robot) at nearly every step, so LKH's tenth of a second a solve
(:func:`~components.planners.tours.lane_tour.solve_gtsp`) is too slow. This heuristic, in
numba, is the classic construction-and-improvement pair of the GTSP literature:

1. nearest neighbour: from the robot, always the cheapest node of a cluster not yet in
   the path;
2. until nothing improves: *or-opt*, every run of 1 to 3 consecutive clusters moved to
   every other place in the path, a moved single cluster with its best node for the new
   place (so a lane may change its sweep direction); then the *cluster optimisation* of
   Fischetti, Salazar and Toth (1997): for the order found, the best node of every
   cluster at once, by a shortest path through the layered clusters (a Viterbi pass).

Costs are the solver's integers (the open path's end costs nothing). The result is the
same on every machine (no randomness, no time limit).
"""

from __future__ import annotations

import numba
import numpy as np

_BIG = np.iinfo(np.int64).max // 8


@numba.njit(cache=True)
def _path_cost(start, cost, sel):  # pragma: no cover - numba
    total = start[sel[0]]
    for k in range(1, sel.shape[0]):
        total += cost[sel[k - 1], sel[k]]
    return total


@numba.njit(cache=True)
def _nearest_neighbour(start, cost, cluster, k):  # pragma: no cover - numba
    n = start.shape[0]
    used = np.zeros(k, dtype=np.bool_)
    sel = np.empty(k, dtype=np.int64)
    cur = -1
    for step in range(k):
        best, pick = _BIG, -1
        for v in range(n):
            if used[cluster[v]]:
                continue
            c = start[v] if cur < 0 else cost[cur, v]
            if c < best:
                best, pick = c, v
        sel[step] = pick
        used[cluster[pick]] = True
        cur = pick
    return sel


@numba.njit(cache=True)
def _reselect(start, cost, cluster, ptr, members, sel):  # pragma: no cover - numba
    """The best node of every cluster for the cluster order of ``sel`` (a Viterbi pass); in place."""
    k = sel.shape[0]
    n = start.shape[0]
    best = np.full(n, _BIG, dtype=np.int64)
    back = np.full(n, -1, dtype=np.int64)
    c0 = cluster[sel[0]]
    for q in range(ptr[c0], ptr[c0 + 1]):
        v = members[q]
        best[v] = start[v]
    for step in range(1, k):
        cp, cn = cluster[sel[step - 1]], cluster[sel[step]]
        for q in range(ptr[cn], ptr[cn + 1]):
            v = members[q]
            for p in range(ptr[cp], ptr[cp + 1]):
                u = members[p]
                c = best[u] + cost[u, v]
                if c < best[v]:
                    best[v], back[v] = c, u
    cl = cluster[sel[k - 1]]
    end, low = -1, _BIG
    for q in range(ptr[cl], ptr[cl + 1]):
        if best[members[q]] < low:
            low, end = best[members[q]], members[q]
    for step in range(k - 1, -1, -1):
        sel[step] = end
        end = back[end]


@numba.njit(cache=True)
def _edge(start, cost, a, b):  # pragma: no cover - numba
    """Cost of the path edge from node ``a`` (-1: the robot) to node ``b`` (-1: the open end)."""
    if b < 0:
        return 0
    return start[b] if a < 0 else cost[a, b]


@numba.njit(cache=True)
def _or_opt_pass(start, cost, cluster, ptr, members, sel):  # pragma: no cover - numba
    """Apply every improving or-opt move found in one sweep; returns whether one was applied."""
    k = sel.shape[0]
    improved = False
    for length in (1, 2, 3):
        i = 0
        while i + length <= k:
            a = sel[i - 1] if i > 0 else -1
            first, last = sel[i], sel[i + length - 1]
            b = sel[i + length] if i + length < k else -1
            gain = _edge(start, cost, a, first) + _edge(start, cost, last, b) - _edge(start, cost, a, b)
            best_delta, best_j, best_node = 0, -1, -1
            for j in range(k + 1):  # insert before position j of the path without the run
                if i <= j <= i + length:
                    continue
                p = sel[j - 1] if j > 0 else -1
                q = sel[j] if j < k else -1
                base = _edge(start, cost, p, q)
                if length == 1:
                    cl = cluster[first]
                    for m in range(ptr[cl], ptr[cl + 1]):
                        v = members[m]
                        d = _edge(start, cost, p, v) + _edge(start, cost, v, q) - base - gain
                        if d < best_delta:
                            best_delta, best_j, best_node = d, j, v
                else:
                    d = _edge(start, cost, p, first) + _edge(start, cost, last, q) - base - gain
                    if d < best_delta:
                        best_delta, best_j, best_node = d, j, first
            if best_j < 0:
                i += 1
                continue
            run = sel[i:i + length].copy()
            if length == 1:
                run[0] = best_node
            rest = np.concatenate((sel[:i], sel[i + length:]))
            j = best_j if best_j < i else best_j - length
            sel[:] = np.concatenate((rest[:j], run, rest[j:]))
            improved = True
    return improved


@numba.njit(cache=True)
def solve_gtsp_fast(start, cost, cluster, k, max_rounds):  # pragma: no cover - numba
    """One node of each of the ``k`` clusters, in path order (see the module docstring)."""
    n = start.shape[0]
    counts = np.zeros(k + 1, dtype=np.int64)
    for v in range(n):
        counts[cluster[v] + 1] += 1
    ptr = np.cumsum(counts)
    members = np.argsort(cluster, kind="mergesort")
    sel = _nearest_neighbour(start, cost, cluster, k)
    _reselect(start, cost, cluster, ptr, members, sel)
    best = _path_cost(start, cost, sel)
    for _ in range(max_rounds):
        if not _or_opt_pass(start, cost, cluster, ptr, members, sel):
            break
        _reselect(start, cost, cluster, ptr, members, sel)
        now = _path_cost(start, cost, sel)
        if now >= best:
            break
        best = now
    return sel


def order_gtsp(start: np.ndarray, cost: np.ndarray, cluster: np.ndarray, max_rounds: int = 50) -> list[int]:
    """One node of each cluster, in visiting order, for a short open path from the start.

    Args:
        start: int64 ``[N]``, the cost from the start to each node.
        cost: int64 ``[N, N]``, node to node (asymmetric; same-cluster entries unused).
        cluster: int64 ``[N]``, clusters ``0..K-1``, each non-empty.
        max_rounds: rounds of or-opt and node choice at most.

    Raises:
        ValueError: arrays of mismatched shapes or clusters not ``0..K-1``.
    """
    start, cost, cluster = (np.ascontiguousarray(x, dtype=np.int64) for x in (start, cost, cluster))
    n = start.shape[0]
    if start.ndim != 1 or cost.shape != (n, n) or cluster.shape != (n,) or n == 0:
        raise ValueError(f"expected start [N], cost [N, N], cluster [N], got {start.shape}, {cost.shape}, "
                         f"{cluster.shape}")
    k = int(cluster.max()) + 1
    if int(cluster.min()) < 0 or np.unique(cluster).shape[0] != k:
        raise ValueError(f"cluster: expected every cluster of 0..{k - 1} used, got {sorted(set(cluster.tolist()))}")
    return [int(v) for v in solve_gtsp_fast(start, cost, cluster, k, int(max_rounds))]
