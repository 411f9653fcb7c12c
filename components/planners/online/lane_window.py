"""What one plan of the replanning lane tour costs: bounded cost searches and the lanes near the robot.

The replanning lane tour (:mod:`~components.planners.online.lane_replan`) makes a plan
every few steps, and a plan prices the travel from the robot and from every lane's end to
every lane's start (a time-priced Dijkstra a source). Two things keep that affordable:

- :func:`bounded_costs`: each search stops once every target's cheapest arrival is known
  (Dijkstra settles states by rising cost and every arrival's extra cost is >= 0, so no
  later state can undercut a target whose best is at or below the cost being settled):
  the same matrix as :func:`~components.planners.tours.lanes.cost_matrix_kernel`, for the
  part of the map between the sources and the targets instead of the whole map;
- :func:`nearest_lanes`: only the ``window`` lanes cheapest to reach from the robot are
  ordered (the robot walks the first few lanes of a plan and the plan is made again as the
  map grows, so the order of the far lanes is never followed).
"""

from __future__ import annotations

import heapq

import numba
import numpy as np

from components.planners.tours.lane_tour import LaneNodes
from components.planners.tours.lanes import INF, STEP_UNITS, Tile


@numba.njit(cache=True)
def bounded_costs(table, step_units, turn_units, sources, entry_tile, entry_add):  # pragma: no cover - numba
    """Cheapest cost from each source state to each pose target: int64 ``[S, T]`` (``INF``: unreachable).

    ``table[u, a]``: the tile that action ``a`` reaches from tile ``u`` (-1: none);
    ``entry_add[j, h]``: target ``j``'s extra cost when its tile ``entry_tile[j]`` is
    reached facing ``h`` (``INF`` rules that arrival out, any other value >= 0).
    """
    n_tiles = table.shape[0]
    n_targets = entry_tile.shape[0]
    first = np.full(n_tiles, -1, dtype=np.int64)  # the targets of each tile, as linked lists
    nxt = np.full(n_targets, -1, dtype=np.int64)
    for j in range(n_targets):
        nxt[j] = first[entry_tile[j]]
        first[entry_tile[j]] = j
    dist = np.full(n_tiles * 8, INF, dtype=np.int64)
    touched = np.empty(n_tiles * 8, dtype=np.int64)
    out = np.full((sources.shape[0], n_targets), INF, dtype=np.int64)
    for i in range(sources.shape[0]):
        best = out[i]
        missing = n_targets
        bound = INF
        n_touched = 0
        heap = [(np.int64(0), np.int64(sources[i]))]
        dist[sources[i]] = 0
        touched[n_touched] = sources[i]
        n_touched += 1
        while len(heap) > 0:
            d, s = heapq.heappop(heap)
            if d > dist[s]:
                continue
            if missing == 0:
                if bound == INF:
                    bound = best.max()
                if d >= bound:
                    break
            u = s // 8
            h = s % 8
            j = first[u]
            while j >= 0:
                if entry_add[j, h] < INF and d + entry_add[j, h] < best[j]:
                    if best[j] == INF:
                        missing -= 1
                    best[j] = d + entry_add[j, h]
                j = nxt[j]
            for a in range(8):
                v = table[u, a]
                if v < 0:
                    continue
                t = abs(a - h)
                t = min(t, 8 - t)
                nd = d + step_units[a] + turn_units * t
                ns = v * 8 + a
                if nd < dist[ns]:
                    if dist[ns] == INF:
                        touched[n_touched] = ns
                        n_touched += 1
                    dist[ns] = nd
                    heapq.heappush(heap, (nd, np.int64(ns)))
        for k in range(n_touched):
            dist[touched[k]] = INF
    return out


def costs(table: np.ndarray, turn_units: int, sources: np.ndarray, nodes: LaneNodes) -> np.ndarray:
    """:func:`bounded_costs` from ``sources`` to the entries of ``nodes``."""
    return bounded_costs(table, STEP_UNITS, np.int64(turn_units), np.ascontiguousarray(sources, dtype=np.int64),
                         nodes.entry_tile, nodes.entry_add)


def nearest_lanes(table: np.ndarray, turn_units: int, start_state: int, nodes: LaneNodes,
                  window: int | None) -> list[tuple[int, tuple[Tile, ...]]]:
    """The ``window`` lanes of ``nodes`` cheapest to reach from ``start_state`` (all of them: None or enough).

    Ties keep the decomposition's order, so the choice is the same on every machine.
    """
    lanes = nodes.lanes
    if window is None or len(lanes) <= window:
        return lanes
    start = costs(table, turn_units, np.array([start_state]), nodes)[0]
    per_lane = np.full(len(lanes), INF, dtype=np.int64)
    np.minimum.at(per_lane, nodes.cluster, start)
    keep = np.sort(np.argsort(per_lane, kind="stable")[:window])
    return [lanes[int(k)] for k in keep]
