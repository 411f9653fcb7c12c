"""Numba kernels of the observation transforms (the CPU path; ``observations_torch`` is the rest).

Like ``components.env.kernel_numba``: a parallel ``prange`` over envs, called on
``tensor.numpy()`` views, writing into output arrays the caller allocated with torch.
Move rules are those of SPEC section 2 (8-connected; a diagonal is blocked by its target
tile, and also by a side tile when ``block_corner_cutting``); outside the map is wall.

Every kernel also reads the known map of an env with a range sensor, whose never-seen
tiles hold ``UNKNOWN``: paths run over known free tiles only (an unknown tile is never
crossed), a move into an unknown tile counts as possible (it may be free), and where no
known dirty tile is left the nearest *frontier target* stands in for it: an unknown tile
one such move from a known free tile. The grid holds no unknown tile, so on it they
compute what they always did.

Nearest dirty tile: ties are broken by distance, then smallest row, then smallest col;
the encoders write ``(d_row, d_col)`` (``mode`` 0) or ``(d_row/|v|, d_col/|v|,
d/(d+scale))`` (``mode`` 1), zeros where no dirty tile is left. ``mode`` 2 writes
``(d_row, d_col, d)`` for :func:`step_toward`, which turns it into the first move of a
shortest path ``(s_row, s_col, d/(d+scale))``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from components.env.constants import DELTAS, DIRTY, OBSTACLE, UNKNOWN
from components.env.kernel_numba import compile_variants, move_blocked

_DELTAS = np.array(DELTAS, dtype=np.int64)
#: Below this many envs a kernel runs serial: a parallel region costs more than the work,
#: and on a busy machine its threads wait for a core (the env's kernels do the same).
PARALLEL_MIN_ENVS = 256
#: ... or below this many grid tiles (the first argument's size, envs x tiles): on 512 5x5
#: rooms the serial TL and DNUT kernels took 7-12 us a call against 21-23 us parallel
#: (issue 19); the env's kernels use the same bound (``kernel_numba.PARALLEL_MIN_CELLS``).
PARALLEL_MIN_CELLS = 2**18
#: Envs per parallel task of the searching kernels: their scratch is allocated once per
#: chunk and restored after each env, not allocated and filled for every env.
CHUNK = 64


def _serial_or_parallel(fn):
    """``fn`` compiled twice (each with its own cache entry, ``compile_variants``); the call
    picks by the batch (the first argument's rows and size: a grid ``[N, H, W]`` or ``[N, H*W]``)."""
    serial, parallel = compile_variants(fn)

    def call(*args):
        grid = args[0]
        big = grid.shape[0] >= PARALLEL_MIN_ENVS and grid.size >= PARALLEL_MIN_CELLS
        return (parallel if big else serial)(*args)

    call.__doc__, call.__name__ = fn.__doc__, fn.__name__
    call.parallel, call.serial = parallel, serial
    return call


@numba.njit(inline="always")
def _encode(out, i, dr, dc, d, found, mode, scale):
    if not found:
        for j in range(out.shape[1]):
            out[i, j] = 0.0
    elif mode == 0:
        out[i, 0] = dr
        out[i, 1] = dc
    elif mode == 2:
        out[i, 0] = dr
        out[i, 1] = dc
        out[i, 2] = d
    else:
        norm = math.sqrt(dr * dr + dc * dc)
        if norm > 0.0:
            out[i, 0] = dr / norm
            out[i, 1] = dc / norm
        else:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
        out[i, 2] = d / (d + scale)


@numba.njit(inline="always")
def frontier_target(g, r, c, block_corner_cutting):
    """Whether ``(r, c)`` is an unknown tile that a move from a known free tile enters."""
    if g[r, c] != UNKNOWN:
        return False
    h, w = g.shape
    for a in range(8):
        fr = r - _DELTAS[a, 0]
        fc = c - _DELTAS[a, 1]
        if 0 <= fr < h and 0 <= fc < w and g[fr, fc] < OBSTACLE and not move_blocked(g, fr, fc, a,
                                                                                     block_corner_cutting):
            return True
    return False


@_serial_or_parallel
def local_view_kernel(grid, pos, heading, values, block_corner_cutting, offsets, out_rewards, out_heading):
    """Tile rewards at ``pos + offsets[k]`` into ``out_rewards [N, K]``; heading one-hot.

    ``values`` float32 ``(dirty, clean, obstacle)``; walls read ``values[2]``. The first 8
    offsets are the action neighbours: a diagonal the env would block (corner cutting)
    reads ``values[2]`` too. ``out_heading`` is ``[N, 8]`` or ``[N, 0]`` (no heading).
    """
    n, h, w = grid.shape
    k_total = offsets.shape[0]
    with_heading = out_heading.shape[1] > 0
    for i in numba.prange(n):
        g = grid[i]
        r = pos[i, 0]
        c = pos[i, 1]
        for k in range(k_total):
            tr = r + offsets[k, 0]
            tc = c + offsets[k, 1]
            if tr < 0 or tr >= h or tc < 0 or tc >= w:
                out_rewards[i, k] = values[2]
            elif k < 8 and block_corner_cutting and move_blocked(g, r, c, k, True):
                out_rewards[i, k] = values[2]
            else:
                out_rewards[i, k] = values[g[tr, tc]]
        if with_heading:
            for a in range(8):
                out_heading[i, a] = 0.0
            out_heading[i, heading[i]] = 1.0


@numba.njit(parallel=True, cache=True, nogil=True)
def build_path_tables(bank_grid, block_corner_cutting, dist_out, order_out):
    """All-pairs path distances of every map, and each source's tiles sorted by them.

    ``dist_out [M, F, F]`` (int16, pre-filled with -1): moves from flat tile p to q, -1
    when unreachable. ``order_out [M, F, F]`` (int16, pre-filled with -1): the tiles
    reachable from p sorted by (distance, row, col), -1 past the last one.
    """
    m_count, h, w = bank_grid.shape
    f = h * w
    for job in numba.prange(m_count * f):
        m = job // f
        p = job % f
        g = bank_grid[m]
        if g[p // w, p % w] == OBSTACLE:
            continue
        d = np.full(f, -1, dtype=np.int32)
        queue = np.empty(f, dtype=np.int32)
        d[p] = 0
        queue[0] = p
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            r, c = u // w, u % w
            for a in range(8):
                if not move_blocked(g, r, c, a, block_corner_cutting):
                    v = (r + _DELTAS[a, 0]) * w + c + _DELTAS[a, 1]
                    if d[v] < 0:
                        d[v] = d[u] + 1
                        queue[tail] = v
                        tail += 1
        start = np.zeros(d[queue[tail - 1]] + 2, dtype=np.int64)
        for q in range(f):
            if d[q] >= 0:
                start[d[q] + 1] += 1
                dist_out[m, p, q] = d[q]
        for level in range(1, start.shape[0]):
            start[level] += start[level - 1]
        for q in range(f):  # increasing flat index: (row, col) order within a level
            if d[q] >= 0:
                order_out[m, p, start[d[q]]] = q
                start[d[q]] += 1


@_serial_or_parallel
def nearest_by_table(grid_flat, pos, map_id, order, dist, width, mode, scale, out):
    """Nearest dirty tile by path distance: the first dirty entry of ``order[m, p]``."""
    n, f = grid_flat.shape
    for i in numba.prange(n):
        r = pos[i, 0]
        c = pos[i, 1]
        p = r * width + c
        m = map_id[i]
        target = -1
        for j in range(f):
            q = order[m, p, j]
            if q < 0:
                break
            if grid_flat[i, q] == DIRTY:
                target = q
                break
        if target >= 0:
            _encode(out, i, float(target // width - r), float(target % width - c),
                    float(dist[m, p, target]), True, mode, scale)
        else:
            _encode(out, i, 0.0, 0.0, 0.0, False, mode, scale)


@_serial_or_parallel
def nearest_by_offsets(grid, pos, offsets, block_corner_cutting, mode, scale, out):
    """Nearest dirty tile by straight-line distance: scan ``offsets`` sorted by length.

    Where none is left, the nearest frontier target by straight line (reachable or not,
    as the straight line ignores obstacles)."""
    n, h, w = grid.shape
    for i in numba.prange(n):
        r = pos[i, 0]
        c = pos[i, 1]
        found = False
        front = -1
        dr = 0
        dc = 0
        for k in range(offsets.shape[0]):
            tr = r + offsets[k, 0]
            tc = c + offsets[k, 1]
            if 0 <= tr < h and 0 <= tc < w:
                code = grid[i, tr, tc]
                if code == DIRTY:
                    dr = offsets[k, 0]
                    dc = offsets[k, 1]
                    found = True
                    break
                if code == UNKNOWN and front < 0 and frontier_target(grid[i], tr, tc, block_corner_cutting):
                    front = k
        if not found and front >= 0:
            dr = offsets[front, 0]
            dc = offsets[front, 1]
            found = True
        _encode(out, i, float(dr), float(dc), math.sqrt(dr * dr + dc * dc), found, mode, scale)


@numba.njit(inline="always")
def _nearest_one(g, r0, c0, block_corner_cutting, mode, scale, out, i, d, queue):
    """``nearest_by_bfs`` for env ``i``; ``d`` (all -1) and ``queue`` are scratch, ``d`` left all -1."""
    h, w = g.shape
    p = r0 * w + c0
    d[p] = 0
    queue[0] = p
    head, tail = 0, 1
    best = p if g[r0, c0] == DIRTY else -1
    best_d = 0
    front = -1
    front_d = 0
    while head < tail:
        u = queue[head]
        head += 1
        if best >= 0 and d[u] >= best_d:
            break
        r, c = u // w, u % w
        for a in range(8):
            if not move_blocked(g, r, c, a, block_corner_cutting):
                v = (r + _DELTAS[a, 0]) * w + c + _DELTAS[a, 1]
                code = g[v // w, v % w]
                if code == UNKNOWN:
                    # Levels only grow along the queue: the first one found is the nearest.
                    if front < 0 or (d[u] + 1 == front_d and v < front):
                        front = v
                        front_d = d[u] + 1
                elif d[v] < 0:
                    d[v] = d[u] + 1
                    queue[tail] = v
                    tail += 1
                    if code == DIRTY and (best < 0 or v < best):
                        best = v
                        best_d = d[v]
    for j in range(tail):
        d[queue[j]] = -1
    if best < 0 and front >= 0:
        best, best_d = front, front_d
    if best >= 0:
        _encode(out, i, float(best // w - r0), float(best % w - c0), float(best_d), True, mode, scale)
    else:
        _encode(out, i, 0.0, 0.0, 0.0, False, mode, scale)


@_serial_or_parallel
def nearest_by_bfs(grid, pos, block_corner_cutting, mode, scale, out):
    """Nearest dirty tile by path distance: a BFS per env that stops after the first level
    holding a dirty tile (no tables: for banks too big to tabulate, and the known map).
    Where no dirty tile is reachable, the nearest frontier target (one move past the
    known free tiles it reaches)."""
    n, h, w = grid.shape
    f = h * w
    for chunk in numba.prange((n + CHUNK - 1) // CHUNK):
        d = np.full(f, -1, dtype=np.int32)
        queue = np.empty(f, dtype=np.int32)
        for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
            _nearest_one(grid[i], pos[i, 0], pos[i, 1], block_corner_cutting, mode, scale, out, i, d, queue)


@numba.njit(inline="always")
def _step_one(g, r0, c0, block_corner_cutting, scale, out, i, level, queue):
    """``step_toward`` for env ``i``; ``level`` (all -1) and ``queue`` are scratch, ``level``
    left all -1."""
    h, w = g.shape
    d = int(out[i, 2])
    off_r = out[i, 0]
    off_c = out[i, 1]
    t = (r0 + int(off_r)) * w + c0 + int(off_c)
    level[t] = 0
    queue[0] = t
    head, tail = 0, 1
    while head < tail:
        u = queue[head]
        head += 1
        if level[u] >= d - 1:
            break
        r, c = u // w, u % w
        for a in range(8):
            if not move_blocked(g, r, c, a, block_corner_cutting):
                v = (r + _DELTAS[a, 0]) * w + c + _DELTAS[a, 1]
                if level[v] < 0 and g[v // w, v % w] != UNKNOWN:
                    level[v] = level[u] + 1
                    queue[tail] = v
                    tail += 1
    best = -1
    best_score = -np.inf
    for a in range(8):
        if move_blocked(g, r0, c0, a, block_corner_cutting):
            continue
        q = (r0 + _DELTAS[a, 0]) * w + c0 + _DELTAS[a, 1]
        if level[q] != d - 1:
            continue
        score = (_DELTAS[a, 0] * off_r + _DELTAS[a, 1] * off_c) / math.sqrt(
            float(_DELTAS[a, 0] * _DELTAS[a, 0] + _DELTAS[a, 1] * _DELTAS[a, 1]))
        if score > best_score:
            best = a
            best_score = score
    for j in range(tail):
        level[queue[j]] = -1
    out[i, 0] = float(_DELTAS[best, 0])
    out[i, 1] = float(_DELTAS[best, 1])
    out[i, 2] = d / (d + scale)


@_serial_or_parallel
def step_toward(grid, pos, block_corner_cutting, scale, out):
    """Rewrite mode-2 rows ``(d_row, d_col, d)`` of ``out`` as ``(s_row, s_col, d/(d+scale))``.

    ``(s_row, s_col)`` is the first move of a shortest path to the target tile: among the
    moves to a neighbour ``d - 1`` moves from the target (a BFS back from the target, no
    deeper than that), the one closest in angle to the straight line, then the lowest
    action. Rows with ``d = 0`` (no dirty tile left) stay zeros. The back search runs
    over known free tiles only (the target itself may be a frontier target).
    """
    n, h, w = grid.shape
    for chunk in numba.prange((n + CHUNK - 1) // CHUNK):
        level = np.full(h * w, -1, dtype=np.int32)
        queue = np.empty(h * w, dtype=np.int32)
        for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
            if out[i, 2] > 0:
                _step_one(grid[i], pos[i, 0], pos[i, 1], block_corner_cutting, scale, out, i, level, queue)
