"""Numba kernels of the coverage observations: dirt distances, coarse maps, the move mask.

Same conventions as ``observations_numba``: a ``prange`` over envs on ``tensor.numpy()`` views,
outputs allocated by the caller, the move rule of ``kernel_numba.move_blocked``, and on
the known map of a range sensor paths over known free tiles only (``observations_numba``).
"""

from __future__ import annotations

import numba
import numpy as np

from components.env.constants import CLEAN, DELTAS, DIRTY, OBSTACLE, UNKNOWN
from components.env.kernel_numba import move_blocked
from components.transforms.ops.observations_numba import CHUNK as _CHUNK
from components.transforms.ops.observations_numba import _serial_or_parallel

_DELTAS = np.array(DELTAS, dtype=np.int64)


@numba.njit(inline="always")
def _moves_to(g, r0, c0, block, d, queue, limit, want):
    """Moves from ``(r0, c0)`` to the nearest tile of code ``want`` (BFS with early exit),
    -1 if none within ``limit`` moves. ``want`` is ``DIRTY``, or ``UNKNOWN`` for the
    nearest frontier target; paths never cross an unknown tile. ``d`` (int32, all -1) and
    ``queue`` are scratch of size H*W; ``d`` is restored to -1 before returning."""
    h, w = g.shape
    if g[r0, c0] == want:
        return 0
    if g[r0, c0] == UNKNOWN:
        return -1
    p = r0 * w + c0
    d[p] = 0
    queue[0] = p
    head, tail = 0, 1
    found = -1
    while head < tail and found < 0:
        u = queue[head]
        head += 1
        if d[u] >= limit:
            break
        r, c = u // w, u % w
        for a in range(8):
            if not move_blocked(g, r, c, a, block):
                v = (r + _DELTAS[a, 0]) * w + c + _DELTAS[a, 1]
                code = g[v // w, v % w]
                if code == UNKNOWN:
                    if want == UNKNOWN:
                        found = d[u] + 1
                        break
                elif d[v] < 0:
                    d[v] = d[u] + 1
                    queue[tail] = v
                    tail += 1
                    if code == want:
                        found = d[v]
                        break
    for j in range(tail):
        d[queue[j]] = -1
    return found


@_serial_or_parallel
def dirt_distance_kernel(grid, pos, block, frontier, out):
    """``out [N, 9]``: moves to the nearest dirty tile from the robot (column 8) and from
    each of its 8 neighbours (columns 0..7, action order); -1 for a blocked neighbour or
    when no dirty tile is reachable. ``frontier``: where no dirty tile is reachable, the
    moves to the nearest frontier target instead (the known map of a range sensor)."""
    n, h, w = grid.shape
    for chunk in numba.prange((n + _CHUNK - 1) // _CHUNK):
        d = np.full(h * w, -1, dtype=np.int32)  # _moves_to leaves it all -1 again
        queue = np.empty(h * w, dtype=np.int32)
        for i in range(chunk * _CHUNK, min(n, (chunk + 1) * _CHUNK)):
            g = grid[i]
            r, c = pos[i, 0], pos[i, 1]
            want = DIRTY
            centre = _moves_to(g, r, c, block, d, queue, h * w, want)
            if centre < 0 and frontier:
                want = UNKNOWN
                centre = _moves_to(g, r, c, block, d, queue, h * w, want)
            out[i, 8] = centre
            for a in range(8):
                if move_blocked(g, r, c, a, block) or centre < 0:
                    out[i, a] = -1
                else:
                    # A neighbour is one move from the robot: its distance is centre +- 1.
                    out[i, a] = _moves_to(g, r + _DELTAS[a, 0], c + _DELTAS[a, 1], block, d, queue,
                                          centre + 2, want)


@numba.njit(inline="always")
def _box(sat, top, left, s, h, w):
    """Sum of the ``s x s`` box at ``(top, left)`` in the summed-area table ``sat``
    (``[H+1, W+1]``), and how many of its tiles lie inside the map."""
    r0, c0 = max(top, 0), max(left, 0)
    r1, c1 = min(top + s, h), min(left + s, w)
    if r1 <= r0 or c1 <= c0:
        return 0, 0
    total = sat[r1, c1] - sat[r0, c1] - sat[r1, c0] + sat[r0, c0]
    return total, (r1 - r0) * (c1 - c0)


#: One summed-area table counts both: dirty tiles in the low 32 bits, obstacles above.
_WALL_UNIT = np.int64(1) << np.int64(32)
_LOW = _WALL_UNIT - np.int64(1)
#: A tile's share of the table, by tile code (branch-free in the inner loop); an unknown
#: tile has a table of its own (the third channel, on the known map only).
_TILE_COUNT = np.zeros(max(DIRTY, OBSTACLE, CLEAN, UNKNOWN) + 1, dtype=np.int64)
_TILE_COUNT[DIRTY], _TILE_COUNT[OBSTACLE] = 1, _WALL_UNIT


@_serial_or_parallel
def coarse_maps_kernel(grid, pos, scales, window, out):
    """``out [N, S, C, k, k]``: per scale ``s`` the share of dirty and of obstacle tiles
    (and, with ``C = 3``, of unknown tiles) in each ``s x s`` block of a ``k x k`` block
    window centred on the robot's block. Outside the map counts as obstacle. A
    summed-area table makes a block 4 reads; dirty and obstacle counts share one table
    (one pass over the grid, one read per corner)."""
    n, h, w = grid.shape
    half = window // 2
    unknown = out.shape[2] == 3
    for chunk in numba.prange((n + _CHUNK - 1) // _CHUNK):
        sat = np.zeros((h + 1, w + 1), dtype=np.int64)  # row 0 and column 0 stay 0
        sat_u = np.zeros((h + 1, w + 1) if unknown else (1, 1), dtype=np.int64)
        for i in range(chunk * _CHUNK, min(n, (chunk + 1) * _CHUNK)):
            g = grid[i]
            for r in range(h):
                row = np.int64(0)
                row_u = np.int64(0)
                for c in range(w):
                    row += _TILE_COUNT[g[r, c]]
                    sat[r + 1, c + 1] = sat[r, c + 1] + row
                    if unknown:
                        row_u += g[r, c] == UNKNOWN
                        sat_u[r + 1, c + 1] = sat_u[r, c + 1] + row_u
            r0, c0 = pos[i, 0], pos[i, 1]
            for si in range(scales.shape[0]):
                s = scales[si]
                inv = 1.0 / (s * s)
                for br in range(window):
                    for bc in range(window):
                        top = r0 + (br - half) * s - s // 2
                        left = c0 + (bc - half) * s - s // 2
                        both, inside = _box(sat, top, left, s, h, w)
                        out[i, si, 0, br, bc] = (both & _LOW) * inv
                        out[i, si, 1, br, bc] = ((both >> np.int64(32)) + s * s - inside) * inv
                        if unknown:
                            out[i, si, 2, br, bc] = _box(sat_u, top, left, s, h, w)[0] * inv


@_serial_or_parallel
def move_mask_kernel(grid, pos, block, out):
    """``out [N, 8]`` bool: whether each move is possible (not into an obstacle or wall)."""
    n = grid.shape[0]
    for i in numba.prange(n):
        for a in range(8):
            out[i, a] = not move_blocked(grid[i], pos[i, 0], pos[i, 1], a, block)
