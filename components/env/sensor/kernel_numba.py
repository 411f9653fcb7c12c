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
def _sense(g, known, r, c, offsets, bits, n_bits, scratch):
    """Write into ``known`` (2-D) the code of every footprint tile seen from ``(r, c)``.

    A seen tile's code never changes but where the robot stands (cleaned when entered), so
    only that tile and the footprint's unknown tiles are looked at: when none is unknown
    (most steps, once a room is explored) that is one read per footprint tile. Otherwise
    one pass marks which of the first ``n_bits`` footprint tiles are obstacles (outside
    the grid counts as one), and each unknown tile's bit set of possible blockers is
    tested against those marks (``rays.SensorRays``).
    """
    h, w = g.shape
    known[r, c] = g[r, c]
    first = -1
    for k in range(1, offsets.shape[0]):
        tr = r + offsets[k, 0]
        tc = c + offsets[k, 1]
        if 0 <= tr < h and 0 <= tc < w and known[tr, tc] == UNKNOWN:
            first = k
            break
    if first < 0:
        return
    words = bits.shape[1]
    for j in range(words):
        scratch[j] = _ZERO
    for k in range(n_bits):
        tr = r + offsets[k, 0]
        tc = c + offsets[k, 1]
        if tr < 0 or tr >= h or tc < 0 or tc >= w or g[tr, tc] == OBSTACLE:
            scratch[k >> 6] |= _ONE << np.uint64(k & 63)
    for k in range(first, offsets.shape[0]):
        tr = r + offsets[k, 0]
        tc = c + offsets[k, 1]
        if tr < 0 or tr >= h or tc < 0 or tc >= w or known[tr, tc] != UNKNOWN:
            continue
        hidden = False
        for j in range(words):
            if bits[k, j] & scratch[j] != _ZERO:
                hidden = True
                break
        if not hidden:
            known[tr, tc] = g[tr, tc]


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


def _reset(mask, grid, pos, dirty, offsets, bits, n_bits, block_corner_cutting, known, known_done):
    """Rows where ``mask`` is True: ``known`` all unknown, then what the start pose sees.

    ``grid``, ``pos`` and ``dirty`` are the state after the env's reset; ``known`` (int8
    ``[N, H, W]``, a copy of the previous one) and ``known_done`` (bool ``[N]``) are written.
    """
    n = grid.shape[0]
    for chunk in numba.prange((n + _CHUNK - 1) // _CHUNK):
        scratch = np.empty(bits.shape[1], dtype=np.uint64)
        for i in range(chunk * _CHUNK, min(n, (chunk + 1) * _CHUNK)):
            if mask[i]:
                known[i, :, :] = UNKNOWN
                _sense(grid[i], known[i], pos[i, 0], pos[i, 1], offsets, bits, n_bits, scratch)
            known_done[i] = dirty[i] == 0 and _no_frontier(known[i], block_corner_cutting)


def _step(grid, pos, action, collision, dirty, offsets, bits, n_bits, block_corner_cutting, known, known_done):
    """Update ``known`` (a copy of the previous one) after an env step, in place.

    ``grid``, ``pos``, ``collision`` and ``dirty`` are the step's results. A row that moved
    senses from its new tile; a blocked row sees what it saw before, and its bumper marks
    the obstacle it drove into (a tile inside the grid). ``known_done[i]``: no dirty tile
    is left and the known map has no frontier; ``docs/sensor.md`` shows this is exactly
    "no known dirty tile and no frontier reachable over known free tiles".
    """
    n, h, w = grid.shape
    for chunk in numba.prange((n + _CHUNK - 1) // _CHUNK):
        scratch = np.empty(bits.shape[1], dtype=np.uint64)
        for i in range(chunk * _CHUNK, min(n, (chunk + 1) * _CHUNK)):
            r = pos[i, 0]
            c = pos[i, 1]
            if collision[i]:
                a = action[i]
                tr = r + _DELTAS[a, 0]
                tc = c + _DELTAS[a, 1]
                if 0 <= tr < h and 0 <= tc < w and grid[i, tr, tc] == OBSTACLE:
                    known[i, tr, tc] = OBSTACLE
            else:
                _sense(grid[i], known[i], r, c, offsets, bits, n_bits, scratch)
            known_done[i] = dirty[i] == 0 and _no_frontier(known[i], block_corner_cutting)


_reset_serial, _reset_parallel = compile_variants(_reset)
_step_serial, _step_parallel = compile_variants(_step)


def sensor_reset_kernel(mask, grid, *args):
    """``_reset`` compiled serial or parallel by batch size (``kernel_numba.run_parallel``)."""
    return (_reset_parallel if run_parallel(grid) else _reset_serial)(mask, grid, *args)


def sensor_step_kernel(grid, *args):
    """``_step`` compiled serial or parallel by batch size (``kernel_numba.run_parallel``)."""
    return (_step_parallel if run_parallel(grid) else _step_serial)(grid, *args)
