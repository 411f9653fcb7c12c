"""``PathArray``: a compact path that reads like a tuple of states."""

from __future__ import annotations

import numpy as np
import pytest

from components.evaluation.path_array import PathArray, PathRecorder


def test_path_array__reads_like_a_tuple_of_states():
    states = [(0, 0, 0), (0, 1, 0), (1, 1, 6)]
    path = PathArray(states)
    assert len(path) == 3 and path[0] == (0, 0, 0) and path[-1] == (1, 1, 6)
    assert all(type(v) is int for v in path[2])
    assert list(path) == states and tuple(states) == path and path == states
    assert path[1:] == states[1:] and isinstance(path[1:], PathArray)
    assert path != states[:2] and path != [(0, 0, 0), (0, 1, 0), (1, 1, 7)]
    assert path.tolist() == [list(s) for s in states]
    assert PathArray() == [] and len(PathArray()) == 0
    with pytest.raises(ValueError, match=r"expected \[T, 3\]"):
        PathArray([(0, 0)])
    with pytest.raises(ValueError):
        path.array[0, 0] = 5  # read-only


def test_path_recorder__grows_past_its_capacity_and_freezes_a_copy():
    rec = PathRecorder(capacity=2)
    for i in range(5):
        rec.append(i, 2 * i, i % 8)
    frozen = rec.freeze()
    rec.append(9, 9, 1)
    assert len(frozen) == 5 and frozen[4] == (4, 8, 4) and len(rec) == 6
    assert frozen.array.nbytes == 5 * 3 * np.dtype(np.int32).itemsize
