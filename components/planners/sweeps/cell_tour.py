"""The order in which to sweep a decomposition's cells, and each cell's start corner.

Every cell can be swept in a few ways (its *variants*: from each of its 4 corners, with
lanes in one or two directions), each with its own entry and exit tile and its own cost
inside the cell. Finding the cell order and the variants that make the whole open path
shortest is a small generalised TSP over ``V K`` nodes (exactly one node of each cell is
visited):

- ``K <=`` :data:`EXACT_MAX_CELLS`: exact, by dynamic programming over subsets of cells
  (Held-Karp with the corner as part of the state);
- more cells: a greedy nearest-entry order improved by 2-opt (reverse a run of cells)
  and or-opt (move a run of 1-3 cells) until no move helps, then a few seeded
  double-bridge kicks, each searched again (iterated local search, up to
  :data:`KICK_MAX_CELLS` cells); every candidate
  order is scored with its best corners, found by a Viterbi pass over the order.

Costs are integers (path length units); the kernels run in numba.
"""

from __future__ import annotations

import numba
import numpy as np

#: Up to this many cells the order is exact (2^K * VK states).
EXACT_MAX_CELLS: int = 12
#: Up to this many cells the local optimum is kicked and searched again (beyond it each kick
#: costs about a second on a 55-cell room, for little gain).
KICK_MAX_CELLS: int = 32
_INF = np.iinfo(np.int64).max // 4


@numba.njit(cache=True)
def _exact_kernel(start_cost, cost, node_cost, k, nv):  # pragma: no cover - numba
    """Held-Karp over (subset of cells, last node); returns the best node sequence."""
    n = nv * k
    full = 1 << k
    dp = np.full((full, n), _INF, dtype=np.int64)
    parent = np.full((full, n), -1, dtype=np.int64)
    for node in range(n):
        dp[1 << (node // nv), node] = start_cost[node] + node_cost[node]
    for mask in range(1, full):
        for node in range(n):
            d = dp[mask, node]
            if d >= _INF:
                continue
            for nxt in range(n):
                bit = 1 << (nxt // nv)
                if mask & bit:
                    continue
                nd = d + cost[node, nxt] + node_cost[nxt]
                if nd < dp[mask | bit, nxt]:
                    dp[mask | bit, nxt] = nd
                    parent[mask | bit, nxt] = node
    last = int(np.argmin(dp[full - 1]))
    out = np.empty(k, dtype=np.int64)
    mask = full - 1
    for i in range(k - 1, -1, -1):
        out[i] = last
        prev = parent[mask, last]
        mask ^= 1 << (last // nv)
        last = prev
    return out


@numba.njit(cache=True)
def _viterbi(order, start_cost, cost, node_cost, nodes, nv):  # pragma: no cover - numba
    """Cost of visiting cells in ``order`` with the best corners; the nodes go to ``nodes``."""
    k = order.shape[0]
    best = np.empty((k, nv), dtype=np.int64)
    back = np.zeros((k, nv), dtype=np.int64)
    for b in range(nv):
        node = order[0] * nv + b
        best[0, b] = start_cost[node] + node_cost[node]
    for i in range(1, k):
        for b in range(nv):
            node = order[i] * nv + b
            best[i, b] = _INF
            for a in range(nv):
                d = best[i - 1, a] + cost[order[i - 1] * nv + a, node]
                if d < best[i, b]:
                    best[i, b], back[i, b] = d, a
            best[i, b] += node_cost[node]
    b = int(np.argmin(best[k - 1]))
    total = best[k - 1, b]
    for i in range(k - 1, -1, -1):
        nodes[i] = order[i] * nv + b
        b = back[i, b]
    return total


@numba.njit(cache=True)
def _greedy_order(start_cost, cost, node_cost, k, nv):  # pragma: no cover - numba
    """Cells by nearest entry from the previous cell's exit (each cell's cheapest corner)."""
    used = np.zeros(k, dtype=np.bool_)
    order = np.empty(k, dtype=np.int64)
    prev = -1
    for i in range(k):
        best, pick = _INF, -1
        for node in range(nv * k):
            if used[node // nv]:
                continue
            d = (start_cost[node] if prev < 0 else cost[prev, node]) + node_cost[node]
            if d < best:
                best, pick = d, node
        used[pick // nv] = True
        order[i] = pick // nv
        prev = pick
    return order


@numba.njit(cache=True)
def _improve(order, start_cost, cost, node_cost, max_rounds, nv):  # pragma: no cover - numba
    """2-opt and or-opt on the cell order (in place) until no move helps; the best nodes."""
    k = order.shape[0]
    nodes = np.empty(k, dtype=np.int64)
    best = _viterbi(order, start_cost, cost, node_cost, nodes, nv)
    trial = order.copy()
    for _ in range(max_rounds):
        improved = False
        for i in range(k - 1):
            for j in range(i + 1, k):
                trial[:] = order
                trial[i:j + 1] = order[i:j + 1][::-1]
                d = _viterbi(trial, start_cost, cost, node_cost, nodes, nv)
                if d < best:
                    best, improved = d, True
                    order[:] = trial
        for length in range(1, 4):
            for i in range(k - length + 1):
                rest = np.concatenate((order[:i], order[i + length:]))
                run = order[i:i + length].copy()
                for j in range(k - length + 1):
                    if j == i:
                        continue
                    trial[:j] = rest[:j]
                    trial[j:j + length] = run
                    trial[j + length:] = rest[j:]
                    d = _viterbi(trial, start_cost, cost, node_cost, nodes, nv)
                    if d < best:
                        best, improved = d, True
                        order[:] = trial
        if not improved:
            break
    _viterbi(order, start_cost, cost, node_cost, nodes, nv)
    return nodes


@numba.njit(cache=True)
def _iterated(order, start_cost, cost, node_cost, max_rounds, kicks, seed, nv):  # pragma: no cover - numba
    """Local search, then ``kicks`` double-bridge perturbations each searched again; the best nodes."""
    np.random.seed(seed)
    k = order.shape[0]
    nodes = _improve(order, start_cost, cost, node_cost, max_rounds, nv)
    best = _viterbi(nodes // nv, start_cost, cost, node_cost, np.empty(k, dtype=np.int64), nv)
    for _ in range(kicks):
        cuts = np.sort(np.random.choice(np.arange(1, k), 3, replace=False))
        base = nodes // nv
        trial = np.concatenate((base[:cuts[0]], base[cuts[2]:], base[cuts[1]:cuts[2]], base[cuts[0]:cuts[1]]))
        found = _improve(trial, start_cost, cost, node_cost, max_rounds, nv)
        d = _viterbi(found // nv, start_cost, cost, node_cost, np.empty(k, dtype=np.int64), nv)
        if d < best:
            best, nodes = d, found
    return nodes


def order_cells(start_cost: np.ndarray, cost: np.ndarray, node_cost: np.ndarray, variants: int = 4,
                max_rounds: int = 20, kicks: int = 8, seed: int = 0) -> list[tuple[int, int]]:
    """The cells' sweep order and variants (start corners) that make the open path short.

    Node ``V * cell + variant`` stands for sweeping ``cell`` in one of its ``V`` ways.

    Args:
        start_cost: int64 ``[VK]``, path length from the robot to a node's entry.
        cost: int64 ``[VK, VK]``, from node ``i``'s exit to node ``j``'s entry.
        node_cost: int64 ``[VK]``, the cost of sweeping the cell that way (a huge value
            rules a variant out).
        variants: V, the ways to sweep a cell (4 corners; 8 with two lane directions).
        max_rounds: rounds of local search (when ``K > EXACT_MAX_CELLS``).
        kicks: perturbations of the local optimum searched again (when
            ``EXACT_MAX_CELLS < K <= KICK_MAX_CELLS``).
        seed: seed of the perturbations (the same problem always gives the same order).

    Returns:
        ``(cell, variant)`` pairs in sweep order, each cell once (exactly optimal for
        ``K <= EXACT_MAX_CELLS``).

    Raises:
        ValueError: shapes that do not fit ``VK`` nodes, or negative costs.
    """
    start_cost, node_cost = (np.ascontiguousarray(a, dtype=np.int64).reshape(-1) for a in (start_cost, node_cost))
    cost = np.ascontiguousarray(cost, dtype=np.int64)
    n, nv = start_cost.shape[0], variants
    if isinstance(nv, bool) or not isinstance(nv, int) or nv < 1:
        raise ValueError(f"variants: expected a positive integer, got {variants!r}")
    if n % nv or cost.shape != (n, n) or node_cost.shape != (n,):
        raise ValueError(f"expected start_cost [{nv}K], cost [{nv}K, {nv}K], node_cost [{nv}K], got "
                         f"{start_cost.shape}, {cost.shape}, {node_cost.shape}")
    if (start_cost < 0).any() or (cost < 0).any() or (node_cost < 0).any():
        raise ValueError("expected non-negative costs, got a negative one (an unreachable cell?)")
    k = n // nv
    if k == 0:
        return []
    if k <= EXACT_MAX_CELLS:
        nodes = _exact_kernel(start_cost, cost, node_cost, k, nv)
    else:
        order = _greedy_order(start_cost, cost, node_cost, k, nv)
        nodes = _iterated(order, start_cost, cost, node_cost, int(max_rounds),
                          int(kicks) if k <= KICK_MAX_CELLS else 0, int(seed), nv)
    return [(int(v) // nv, int(v) % nv) for v in nodes]
