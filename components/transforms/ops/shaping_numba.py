"""Numba kernel of ``StackedValueShaping``'s step: the streak and the shaped reward in one call.

The torch path takes eight small tensor operations (and as many allocations) a step; on a
512-env batch their dispatch costs more than the arithmetic. The kernel does the same
arithmetic in the same precision (float64 sum, clamped to float32's range, rounded to
float32 once), so it is bit for bit equal (``tests/transforms/test_stacked_shaping.py``).
"""

from __future__ import annotations

import numba
import numpy as np

_F32_MAX = float(np.finfo(np.float32).max)


@numba.njit(cache=True, nogil=True)
def stacked_value_step(reward, streak, k_prev, powers, k_out, shaped_out):
    """One step of RS over ``N`` rows (serial: a parallel region costs more than the work).

    Args:
        reward: float32 ``[N]``, the env's reward.
        streak: float32 ``[N]``, what the streak reads (``>= 0`` extends it, else 0).
        k_prev: int64 ``[N]``, the streak before the step.
        powers: float64 ``[cap + 1]``, ``base**k`` for ``k = 0..cap``.
        k_out: int64 ``[N]``, receives the streak after the step (capped).
        shaped_out: float32 ``[N]``, receives ``reward + base**k``.
    """
    cap = powers.shape[0] - 1
    for i in range(reward.shape[0]):
        k = k_prev[i] + 1 if streak[i] >= 0 else 0
        if k > cap:
            k = cap
        k_out[i] = k
        s = np.float64(reward[i]) + powers[k]
        if s > _F32_MAX:
            s = _F32_MAX
        elif s < -_F32_MAX:
            s = -_F32_MAX
        shaped_out[i] = np.float32(s)
