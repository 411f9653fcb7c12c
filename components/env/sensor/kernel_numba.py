"""The range sensor as numba kernels: the CPU backend of ``CleaningEnv``'s known map.

``kernel_torch`` beside this spells the same rules in torch; ``tests/env/test_backends.py``
proves both give identical known maps. Like the env's step kernels, each works on fresh
arrays the caller cloned, so tensordicts handed out earlier never change.
"""

from __future__ import annotations

import numba
import numpy as np

from components.env.constants import DELTAS, OBSTACLE, UNKNOWN
from components.env.kernel_numba import compile_variants, move_blocked, run_parallel

_DELTAS = np.array(DELTAS, dtype=np.int64)
_ONE = np.uint64(1)
_ZERO = np.uint64(0)
#: Envs per parallel task: the sensor's bit-set scratch is allocated once per chunk.
_CHUNK = 64


@numba.njit(inline="always")
def _first_unknown(known, r, c, h, w, offsets, flat, interior):
    """The first footprint tile (past the robot's own) still unknown, -1 if none."""
    p = r * w + c
    for k in range(1, offsets.shape[0]):
        if interior:
            if known[p + flat[k]] == UNKNOWN:
                return k
        else:
            tr = r + offsets[k, 0]
            tc = c + offsets[k, 1]
            if 0 <= tr < h and 0 <= tc < w and known[tr * w + tc] == UNKNOWN:
                return k
    return -1


@numba.njit(inline="always")
def _shown(k, start, bits, scratch):
    """Whether one of footprint tile ``k``'s sets (rows ``start[k]..`` of ``bits``) holds no
    obstacle marked in ``scratch``."""
    for s in range(start[k], start[k + 1]):
        clear = True
        for j in range(bits.shape[1]):
            if bits[s, j] & scratch[j] != _ZERO:
                clear = False
                break
        if clear:
            return True
    return False


@numba.njit(inline="always")
def _sense(g, known, r, c, h, w, offsets, flat, reach, start, bits, n_bits, scratch):
    """Write into ``known`` (one env's flat ``[H*W]`` row) every footprint tile seen from ``(r, c)``.

    A seen tile's code never changes but where the robot stands (cleaned when entered), so
    only that tile and the footprint's unknown tiles are looked at: when none is unknown
    (most steps, once a room is explored) that is one read per footprint tile. Otherwise
    one pass marks which of the first ``n_bits`` footprint tiles are obstacles (outside the
    grid counts as one), and each unknown tile's sets of tiles that must be free
    (``rays.SensorRays.bits``) are tested against those marks. ``g`` is the env's flat grid
    row, ``flat`` the offsets as flat steps, ``reach`` the footprint's half-width: where
    the whole footprint lies inside the grid (most steps, in rooms of some size) a tile is
    one add away and no bound is checked.
    """
    p = r * w + c
    known[p] = g[p]
    interior = r >= reach and r + reach < h and c >= reach and c + reach < w
    first = _first_unknown(known, r, c, h, w, offsets, flat, interior)
    if first < 0:
        return
    words = bits.shape[1]
    for j in range(words):
        scratch[j] = _ZERO
    for k in range(n_bits):
        if interior:
            wall = g[p + flat[k]] == OBSTACLE
        else:
            tr = r + offsets[k, 0]
            tc = c + offsets[k, 1]
            wall = tr < 0 or tr >= h or tc < 0 or tc >= w or g[tr * w + tc] == OBSTACLE
        if wall:
            scratch[k >> 6] |= _ONE << np.uint64(k & 63)
    for k in range(first, offsets.shape[0]):
        if interior:
            q = p + flat[k]
        else:
            tr = r + offsets[k, 0]
            tc = c + offsets[k, 1]
            if tr < 0 or tr >= h or tc < 0 or tc >= w:
                continue
            q = tr * w + tc
        if known[q] == UNKNOWN and _shown(k, start, bits, scratch):
            known[q] = g[q]


@numba.njit(inline="always")
def _no_frontier(known, block_corner_cutting):
    """Whether no known free tile has a move (judged on ``known``, unknown tiles counted as
    free) into an unknown tile."""
    h, w = known.shape
    for r in range(h):
        for c in range(w):
            if known[r, c] >= OBSTACLE:
                continue
            for a in range(8):
                if not move_blocked(known, r, c, a, block_corner_cutting) \
                        and known[r + _DELTAS[a, 0], c + _DELTAS[a, 1]] == UNKNOWN:
                    return False
    return True


@numba.njit(inline="always")
def _knows_done(known, dirty, block_corner_cutting, known_done):
    """``known_done``: no dirty tile left and no frontier. A loop of its own: folded into
    the sensing loop it cost 27 ns a row even where nothing is left to check; serial: a
    parallel region of its own costs more than the rare rows with nothing dirty left."""
    for i in range(known.shape[0]):
        known_done[i] = False
        if dirty[i] == 0:
            known_done[i] = _no_frontier(known[i], block_corner_cutting)


@numba.njit(inline="always")
def _sense_rows(grid, pos, rows, want, fill, offsets, start, bits, n_bits, known):
    """``_sense`` for every row ``i`` where ``rows[i] == want``, in parallel chunks; with
    ``fill`` the row's known map is first made all unknown (a reset)."""
    n, h, w = grid.shape
    flat, reach = offsets[:, 0] * w + offsets[:, 1], np.abs(offsets).max()
    grid_flat, known_flat = grid.reshape(n, h * w), known.reshape(n, h * w)
    for chunk in numba.prange((n + _CHUNK - 1) // _CHUNK):
        scratch = np.empty(bits.shape[1], dtype=np.uint64)
        for i in range(chunk * _CHUNK, min(n, (chunk + 1) * _CHUNK)):
            if rows[i] == want:
                if fill:
                    known[i, :, :] = UNKNOWN
                _sense(grid_flat[i], known_flat[i], pos[i, 0], pos[i, 1], h, w, offsets, flat, reach, start, bits,
                       n_bits, scratch)


def _reset(mask, grid, pos, dirty, offsets, start, bits, n_bits, block_corner_cutting, known, known_done):
    """Rows where ``mask`` is True: ``known`` all unknown, then what the start pose sees.

    ``grid``, ``pos`` and ``dirty`` are the state after the env's reset; ``known`` (int8
    ``[N, H, W]``, a copy of the previous one) and ``known_done`` (bool ``[N]``) are written.
    """
    _sense_rows(grid, pos, mask, True, True, offsets, start, bits, n_bits, known)
    _knows_done(known, dirty, block_corner_cutting, known_done)


def _step(grid, pos, action, collision, new_tile, dirty, offsets, start, bits, n_bits, block_corner_cutting, known,
          known_done):
    """Update ``known`` (a copy of the previous one) after an env step, in place.

    ``grid``, ``pos``, ``collision``, ``new_tile`` and ``dirty`` are the step's results. A
    row that entered a new tile senses from it. Any other row learns nothing new by
    looking: what a pose sees depends on the obstacles alone, which never change, and a
    tile that is already clean is one the robot stood on and looked from before (it
    stays clean in the known map). A blocked row's bumper marks the obstacle tile that
    blocked it (inside the grid; not a target behind a side tile that blocked the
    diagonal first). ``known_done[i]``: no dirty tile is left and the
    known map has no frontier; ``docs/sensor.md`` shows this is exactly
    "no known dirty tile and no frontier reachable over known free tiles". Three loops,
    one parallel: with the bumper inside the sensing loop that loop ran 3x slower at
    radius 1, and a parallel region of their own costs the cheap loops more than they do.
    """
    n, h, w = grid.shape
    _sense_rows(grid, pos, new_tile, True, False, offsets, start, bits, n_bits, known)
    for i in range(n):
        if collision[i]:
            r, c, a = pos[i, 0], pos[i, 1], action[i]
            tr, tc = r + _DELTAS[a, 0], c + _DELTAS[a, 1]
            if not (0 <= tr < h and 0 <= tc < w) or grid[i, tr, tc] != OBSTACLE:
                continue
            # Blocked by a side tile first (no corner cutting), the robot never touched the target.
            if not (block_corner_cutting and (a & 1) == 1
                    and (grid[i, r, tc] == OBSTACLE or grid[i, tr, c] == OBSTACLE)):
                known[i, tr, tc] = OBSTACLE
    _knows_done(known, dirty, block_corner_cutting, known_done)


_reset_serial, _reset_parallel = compile_variants(_reset)
_step_serial, _step_parallel = compile_variants(_step)


def sensor_reset_kernel(mask, grid, *args):
    """``_reset`` compiled serial or parallel by batch size (``kernel_numba.run_parallel``)."""
    return (_reset_parallel if run_parallel(grid) else _reset_serial)(mask, grid, *args)


def sensor_step_kernel(grid, *args):
    """``_step`` compiled serial or parallel by batch size (``kernel_numba.run_parallel``)."""
    return (_step_parallel if run_parallel(grid) else _step_serial)(grid, *args)
