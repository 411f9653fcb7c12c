"""The step and reset rules as a parallel numba kernel: the CPU backend of ``CleaningEnv``.

The rules are those of SPEC section 2; ``kernel_torch`` spells the same rules in torch
for other devices, and ``tests/env/test_backends.py`` proves both give identical
trajectories. Each kernel reads the previous state and writes the next one into fresh
arrays, so tensordicts handed out earlier (rollouts) are never changed afterwards.
"""

from __future__ import annotations

import math
import types
from collections.abc import Callable

import numba
import numpy as np
from numba.core.registry import CPUDispatcher as Dispatcher

from components.env.constants import CLEAN, DELTAS, DIRTY, N_HEADINGS, OBSTACLE, STRAIGHT_M

_DELTAS = np.array(DELTAS, dtype=np.int64)
_DIAG_M = STRAIGHT_M * math.sqrt(2.0)
#: Below this many envs the serial kernels win: a parallel region costs more than the
#: work, and on a busy machine its threads wait for a core (measured 10x slower at N=1).
PARALLEL_MIN_ENVS = 256
#: ... and below this many grid tiles in the batch (envs x H x W), too: one 512-env step of
#: the default recipe (5x5 rooms, 12,800 tiles) ran 12% faster with every kernel serial, and
#: 512 ``living20`` envs (204,800) no slower (issue 19; ``benchmarks/RESULTS.md``).
PARALLEL_MIN_CELLS = 2**18


def run_parallel(grid) -> bool:
    """Whether a kernel over the batch ``grid`` ``[N, H, W]`` (numpy) should run parallel."""
    return grid.shape[0] >= PARALLEL_MIN_ENVS and grid.size >= PARALLEL_MIN_CELLS


@numba.njit(inline="always", cache=True)
def move_blocked(g, r, c, a, block_corner_cutting):
    """Whether the move from ``(r, c)`` in heading ``a`` is blocked on the 2-D grid ``g``:
    by the map edge, an obstacle target, or (``block_corner_cutting``) an obstacle side
    tile of a diagonal. The one statement of this rule; the transforms' kernels use it too."""
    h, w = g.shape
    nr = r + _DELTAS[a, 0]
    nc = c + _DELTAS[a, 1]
    if nr < 0 or nr >= h or nc < 0 or nc >= w or g[nr, nc] == OBSTACLE:
        return True
    if block_corner_cutting and (a & 1) == 1:
        return g[r, nc] == OBSTACLE or g[nr, c] == OBSTACLE
    return False


def _step(grid, pos, heading, steps, dirty, action, max_steps, rewards, block_corner_cutting,
                grid_out, pos_out, heading_out, steps_out, dirty_out,
                reward, tile_reward, turns, distance, collision, new_tile, terminated, truncated):
    """Advance every env one step.

    ``grid_out`` must already hold a copy of ``grid`` (a torch clone is several times
    faster than a copy inside the kernel); only the entered tile is written.

    Args are int8 ``grid [N,H,W]``, int64 ``pos [N,2]``, ``heading/steps/dirty/action [N]``,
    ``rewards = (dirty, clean, obstacle, per_turn)`` float64; outputs of the same shapes
    (per-step outputs ``[N]``). Returns the number of actions outside 0..7 (nothing is
    written for those rows; the caller raises).
    """
    n, h, w = grid.shape
    bad = 0
    for i in numba.prange(n):
        a = action[i]
        if a < 0 or a >= N_HEADINGS:
            bad += 1
            continue
        d = abs(a - heading[i])
        t = min(d, N_HEADINGS - d)
        r = pos[i, 0]
        c = pos[i, 1]
        nr = r + _DELTAS[a, 0]
        nc = c + _DELTAS[a, 1]
        diagonal = (a & 1) == 1
        blocked = move_blocked(grid[i], r, c, a, block_corner_cutting)
        left = dirty[i]
        if blocked:
            tr = rewards[2]
            pos_out[i, 0] = r
            pos_out[i, 1] = c
            distance[i] = 0.0
            new_tile[i] = False
        else:
            fresh = grid[i, nr, nc] == DIRTY
            if fresh:
                tr = rewards[0]
                grid_out[i, nr, nc] = CLEAN
                left -= 1
            else:
                tr = rewards[1]
            pos_out[i, 0] = nr
            pos_out[i, 1] = nc
            distance[i] = _DIAG_M if diagonal else STRAIGHT_M
            new_tile[i] = fresh
        heading_out[i] = a
        s = steps[i] + 1
        steps_out[i] = s
        dirty_out[i] = left
        turns[i] = t
        collision[i] = blocked
        tile_reward[i] = tr
        reward[i] = tr + rewards[3] * t
        done = left == 0
        terminated[i] = done
        truncated[i] = (not done) and s >= max_steps
    return bad


def _reset(mask, map_id, start, start_heading,
                 bank_grid, bank_dirty, grid, pos, heading, steps, dirty):
    """Reset the rows where ``mask`` is True, in place, from the map bank.

    ``bank_grid [M,H,W]`` holds each map's initial grid (reachable tiles dirty, the rest
    obstacle), ``bank_dirty [M]`` its reachable tile count; ``start [N,2]`` and
    ``start_heading [N]`` are the chosen starts of each row.
    """
    n = grid.shape[0]
    for i in numba.prange(n):
        if not mask[i]:
            continue
        m = map_id[i]
        grid[i] = bank_grid[m]
        r = start[i, 0]
        c = start[i, 1]
        grid[i, r, c] = CLEAN
        pos[i, 0] = r
        pos[i, 1] = c
        heading[i] = start_heading[i]
        steps[i] = 0
        dirty[i] = bank_dirty[m] - 1


def compile_variants(fn: Callable) -> tuple[Dispatcher, Dispatcher]:
    """``(serial, parallel)``: ``fn`` compiled by ``numba.njit`` (cached, nogil) both ways.

    Each variant compiles a copy of ``fn`` under its own ``__qualname__``: numba's on-disk
    cache is keyed by the function's name, line, signature and bytecode, not by its
    compile options, so two cached variants of one function share one cache entry and the
    second loads the first's code (measured: the "serial" step kernel ran the parallel
    one's code, 16.6 us a call at N = 1 against 1.7 us for real serial code).
    """
    def variant(parallel: bool) -> Dispatcher:
        copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__, fn.__defaults__, fn.__closure__)
        copy.__qualname__ = f"{fn.__qualname__}_{'parallel' if parallel else 'serial'}"
        copy.__doc__ = fn.__doc__
        return numba.njit(parallel=parallel, cache=True, nogil=True)(copy)
    return variant(False), variant(True)


_step_serial, _step_parallel = compile_variants(_step)
_reset_serial, _reset_parallel = compile_variants(_reset)


def step_kernel(grid, *args):
    """``_step`` compiled serial or parallel by batch size (see ``PARALLEL_MIN_ENVS``)."""
    kernel = _step_parallel if run_parallel(grid) else _step_serial
    return kernel(grid, *args)


def reset_kernel(mask, map_id, start, start_heading, bank_grid, bank_dirty, grid, *state):
    """``_reset`` compiled serial or parallel by batch size (``run_parallel`` of ``grid``)."""
    kernel = _reset_parallel if run_parallel(grid) else _reset_serial
    return kernel(mask, map_id, start, start_heading, bank_grid, bank_dirty, grid, *state)
