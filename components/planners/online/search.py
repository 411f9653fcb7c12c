"""Time-priced searches on a known map: the shortest way to the nearest target over known free tiles.

An online planner may only drive over tiles it has seen to be free. The searches here run
on one row of the env's ``"known"`` map (0 dirty, 1 clean, 2 obstacle, 3 unknown) directly,
so nothing has to be rebuilt when the map grows:

- a move is judged on the known map by the env's rule (SPEC section 2): its target must
  not be a known obstacle (nor the wall); with ``block_corner_cutting`` a diagonal also
  needs both side tiles known to be free (an unknown side tile might block it);
- a path only ever leaves a known free tile; an unknown tile can be the *last* tile of a
  path (a frontier target), never one it passes through;
- the cost is cleaning time in path units, as the lane tour prices it: 10000 a straight
  move, 14142 a diagonal one, ``turn_units`` per 45-degree turn
  (:func:`~components.planners.tours.lanes.turn_cost_units`), the turn from the current
  heading included. Among equal costs the lowest state index wins (a fixed order).

Every search is a Dijkstra over ``(tile, heading)`` states that stops at the first
target it settles, so its cost is what it explored, not the size of the map; the scratch
arrays are kept by :class:`Scratch` and restored after each search.
"""

from __future__ import annotations

import heapq

import numba
import numpy as np

from components.env.constants import DELTAS, DIRTY, N_HEADINGS, OBSTACLE, UNKNOWN

_INF = np.iinfo(np.int64).max // 4
_DELTAS = np.array(DELTAS, dtype=np.int64)
#: What a search looks for (bit flags of ``targets``).
DIRTY_TARGET = 1
UNKNOWN_TARGET = 2


@numba.njit(cache=True)
def move_ok(known, r, c, a, bcc):  # pragma: no cover - numba
    """Whether a move from ``(r, c)`` in heading ``a`` may be planned on ``known`` (target not checked for unknown)."""
    h, w = known.shape
    nr, nc = r + _DELTAS[a, 0], c + _DELTAS[a, 1]
    if nr < 0 or nr >= h or nc < 0 or nc >= w or known[nr, nc] == OBSTACLE:
        return False
    if bcc and a % 2 == 1 and (known[r, nc] >= OBSTACLE or known[nr, c] >= OBSTACLE):
        return False
    return True


@numba.njit(cache=True)
def nearest_kernel(known, r0, c0, h0, bcc, turn_units, targets, add, dist, prev, touched):  # pragma: no cover
    """Actions of the cheapest path from ``(r0, c0, h0)`` to the nearest target tile.

    ``targets``: bit flags, :data:`DIRTY_TARGET` (known dirty tiles) and/or
    :data:`UNKNOWN_TARGET` (unknown tiles one legal move from a known free one).
    ``add[h]``: extra cost of arriving at a target facing ``h`` (e.g. the turn into a lane).
    ``dist`` (all ``_INF``), ``prev`` (all -1), ``touched``: scratch of ``H * W * 8`` entries,
    restored before returning. Returns the actions (empty: no target reachable).
    """
    h, w = known.shape
    n = h * w * 8
    src = r0 * w + c0
    s0 = src * 8 + h0
    n_touched = 1
    touched[0] = s0
    dist[s0] = 0
    heap = [(np.int64(0), np.int64(s0))]
    found = -1
    while len(heap) > 0:
        d, s = heapq.heappop(heap)
        if s >= n:  # a target's arrival, its heading priced in: the cheapest of all
            found = s - n
            break
        if d > dist[s]:
            continue
        u = s // 8
        hh = s % 8
        ur = u // w
        uc = u % w
        code = known[ur, uc]
        if u != src and ((targets & 1 and code == DIRTY) or (targets & 2 and code == UNKNOWN)):
            heapq.heappush(heap, (d + add[hh], np.int64(s + n)))
            continue  # a path never runs on through a target (nor through an unknown tile)
        if code >= OBSTACLE:
            continue
        for a in range(8):
            if not move_ok(known, ur, uc, a, bcc):
                continue
            vr = ur + _DELTAS[a, 0]
            vc = uc + _DELTAS[a, 1]
            if known[vr, vc] == UNKNOWN and not targets & 2:
                continue
            t = abs(a - hh)
            t = min(t, 8 - t)
            nd = d + (14142 if a % 2 == 1 else 10000) + turn_units * t
            ns = (vr * w + vc) * 8 + a
            if nd < dist[ns]:
                if dist[ns] == _INF:
                    touched[n_touched] = ns
                    n_touched += 1
                dist[ns] = nd
                prev[ns] = s
                heapq.heappush(heap, (nd, np.int64(ns)))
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
    for k in range(n_touched):
        dist[touched[k]] = _INF
        prev[touched[k]] = -1
    return out


class Scratch:
    """The search's scratch arrays, one set a map shape, made once and reused."""

    def __init__(self) -> None:
        self._sets: dict[tuple[int, int], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def get(self, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        key = (int(shape[0]), int(shape[1]))
        if key not in self._sets:
            n = key[0] * key[1] * N_HEADINGS
            self._sets[key] = (np.full(n, _INF, dtype=np.int64), np.full(n, -1, dtype=np.int64),
                               np.empty(n, dtype=np.int64))
        return self._sets[key]


_NO_ADD = np.zeros(N_HEADINGS, dtype=np.int64)


def nearest_path(known: np.ndarray, state: tuple[int, int, int], scratch: Scratch, *, targets: int,
                 turn_units: int, block_corner_cutting: bool = False, add: np.ndarray | None = None) -> list[int]:
    """The actions of the cheapest path over known free tiles to the nearest target (see :func:`nearest_kernel`).

    Args:
        known: int8 ``[H, W]``, one row of the env's ``"known"``.
        state: ``(row, col, heading)`` of the robot.
        scratch: the caller's :class:`Scratch`.
        targets: :data:`DIRTY_TARGET` and/or :data:`UNKNOWN_TARGET`.
        turn_units: path units a 45-degree turn costs.
        block_corner_cutting: the env's diagonal rule.
        add: int64 ``[8]``, extra cost of arriving facing each heading (default none).

    Returns:
        The actions, first first; empty when no target can be reached.
    """
    known = np.ascontiguousarray(known, dtype=np.int8)
    r, c, h = (int(v) for v in state)
    return [int(a) for a in nearest_kernel(known, r, c, h, bool(block_corner_cutting), np.int64(turn_units),
                                           np.int64(targets), _NO_ADD if add is None else add,
                                           *scratch.get(known.shape))]


__all__ = ["DIRTY_TARGET", "UNKNOWN_TARGET", "Scratch", "move_ok", "nearest_path"]
