"""A robot's path as one compact ``int32 [T, 3]`` array that reads like a tuple of states.

An episode on a large room is hundreds of thousands of steps; as Python tuples its path
alone took hundreds of bytes a state. :class:`PathArray` keeps 12 bytes a state and still
behaves as the ``Sequence[PathState]`` the reports and tests read: ``len``, indexing (a
``(row, col, heading)`` tuple of ints), slicing, iteration and ``==`` with any sequence
of states. :class:`PathRecorder` appends states in amortised O(1) without a Python
object per state.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import overload

import numpy as np

from components.evaluation.metrics import PathState

_DTYPE = np.int32


class PathArray(Sequence[PathState]):
    """Read-only ``(row, col, heading)`` states, start first.

    Args:
        states: anything ``np.asarray`` turns into ``[T, 3]`` integers (``T`` may be 0).

    Raises:
        ValueError: not a ``[T, 3]`` table of states.
    """

    __slots__ = ("array",)

    def __init__(self, states: object = ()) -> None:
        array = np.asarray(states, dtype=_DTYPE)
        if array.size == 0:
            array = array.reshape(0, 3)
        if array.ndim != 2 or array.shape[1] != 3:
            raise ValueError(f"path: expected [T, 3] (row, col, heading) states, got shape {array.shape}")
        array = array.copy() if array.flags.writeable else array
        array.setflags(write=False)
        self.array: np.ndarray = array

    def __len__(self) -> int:
        return int(self.array.shape[0])

    @overload
    def __getitem__(self, index: int) -> PathState: ...
    @overload
    def __getitem__(self, index: slice) -> "PathArray": ...

    def __getitem__(self, index: int | slice) -> PathState | "PathArray":
        if isinstance(index, slice):
            return PathArray(self.array[index])
        r, c, h = self.array[index].tolist()
        return (r, c, h)

    def __iter__(self) -> Iterator[PathState]:
        return (tuple(s) for s in self.array.tolist())  # type: ignore[misc]

    def tolist(self) -> list[list[int]]:
        """``[[row, col, heading], ...]``: the ``results.json`` form."""
        return self.array.tolist()

    def __eq__(self, other: object) -> bool:
        if isinstance(other, PathArray):
            return np.array_equal(self.array, other.array)
        if isinstance(other, Sequence) and not isinstance(other, str):
            try:
                theirs = np.asarray(other, dtype=np.int64)
            except (ValueError, TypeError):
                return False
            return len(other) == len(self) and (len(self) == 0 or np.array_equal(self.array, theirs))
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.array.tobytes())

    def __repr__(self) -> str:
        head = ", ".join(str(s) for s in self.array[:3].tolist())
        return f"PathArray({len(self)} states: {head}{', ...' if len(self) > 3 else ''})"


class PathRecorder:
    """Collects one row's states step by step into a growing ``int32`` buffer."""

    def __init__(self, capacity: int = 1024) -> None:
        self._buf = np.empty((max(int(capacity), 1), 3), dtype=_DTYPE)
        self._n = 0

    def append(self, row: int, col: int, heading: int) -> None:
        if self._n == len(self._buf):
            self._buf = np.concatenate([self._buf, np.empty_like(self._buf)])
        self._buf[self._n] = (row, col, heading)
        self._n += 1

    def __len__(self) -> int:
        return self._n

    def freeze(self) -> PathArray:
        """The states so far, as a :class:`PathArray` (a copy: the recorder can go on)."""
        return PathArray(self._buf[: self._n].copy())
