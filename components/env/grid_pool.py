"""``GridPool``: the memory of earlier steps' grids, reused once nothing holds them.

Every step hands out a new grid tensor (the tensordicts of earlier steps must keep theirs:
rollouts and collectors read them later), so each step copies the whole ``[N, H, W]`` grid.
For a 3000x3000 room a fresh 9 MB tensor a step cost 2.4 ms, most of it the allocator
mapping and faulting in new pages; copying into memory already in use costs 1 ms. The pool
keeps a few grids' arrays and hands one out again only when no tensor, view or storage
of it is left anywhere: a tensor made by ``torch.from_numpy`` holds one reference to its
array through its storage, however many views share it, so the array's reference count
says when the last of them is gone.
"""

from __future__ import annotations

import sys

import numpy as np
import torch

#: Grids below this many bytes are cloned as before (small allocations are cheap).
POOL_MIN_BYTES = 1 << 20
#: Arrays the pool keeps; a caller holding more grids than this gets fresh ones.
POOL_SIZE = 4
#: ``sys.getrefcount`` of a kept array that nothing else holds: the pool's list, the loop
#: variable and the call's own argument.
_UNUSED_REFS = 3


class GridPool:
    """Copies of a CPU grid tensor, made into the memory of grids nobody holds any more."""

    def __init__(self) -> None:
        self._arrays: list[np.ndarray] = []

    def copy_of(self, grid: torch.Tensor) -> torch.Tensor:
        """A new tensor equal to ``grid`` (CPU, contiguous), sharing memory with no live tensor."""
        if grid.device.type != "cpu" or grid.nbytes < POOL_MIN_BYTES:
            return grid.clone()
        out = self._unused(grid.shape, grid.numpy().dtype)
        np.copyto(out, grid.numpy())
        return torch.from_numpy(out)

    def _unused(self, shape: torch.Size, dtype: np.dtype) -> np.ndarray:
        for array in self._arrays:
            if sys.getrefcount(array) == _UNUSED_REFS and array.shape == tuple(shape) and array.dtype == dtype:
                return array
        array = np.empty(tuple(shape), dtype=dtype)
        if len(self._arrays) < POOL_SIZE:
            self._arrays.append(array)
        else:  # keep the newest: an array of another shape, or held for long, is left to the GC
            self._arrays = [*self._arrays[1:], array]
        return array
