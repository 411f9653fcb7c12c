"""Boustrophedon cells: critical points open and close cells, cells partition the tiles, sweeps
run from the four corners. Maps are non-square so a row/col mix-up shows."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.planners.sweeps.decomposition import Cell, decompose, segments
from conftest import draw


def test_segments__runs_of_free_rows_per_column():
    mask = ~draw("..#", "#..", "...", "..#").obstacles
    assert segments(mask) == [[(0, 0), (2, 3)], [(0, 3)], [(1, 2)]]


@pytest.mark.parametrize("axis", [0, 1])
def test_decompose__empty_rectangle_is_one_cell(axis):
    (cell,) = decompose(np.ones((3, 5), dtype=bool), axis)
    lanes, length = (5, 3) if axis == 1 else (3, 5)
    assert len(cell.segments) == lanes and all(last - first + 1 == length for _, first, last in cell.segments)
    assert cell.size == 15


def test_decompose__obstacle_in_the_middle_gives_four_cells_with_a_column_sweep():
    mask = ~draw(".........", ".........", "...###...", "...###...", ".........").obstacles
    cells = decompose(mask, axis=1)
    assert [c.segments for c in cells] == [
        ((0, 0, 4), (1, 0, 4), (2, 0, 4)),  # left of the obstacle: open until the split
        ((3, 0, 1), (4, 0, 1), (5, 0, 1)),  # above it
        ((3, 4, 4), (4, 4, 4), (5, 4, 4)),  # below it
        ((6, 0, 4), (7, 0, 4), (8, 0, 4)),  # right of it, after the merge
    ]
    assert len(decompose(mask, axis=0)) == 4  # rows: above, left, right, below


def test_decompose__a_u_shape_splits_only_where_the_sweep_line_gains_a_segment():
    mask = ~draw(".##.", ".##.", "....").obstacles
    # Columns: one segment in every column, so the U is one cell (a lane may be a single tile).
    (cell,) = decompose(mask, axis=1)
    assert cell.segments == ((0, 0, 2), (1, 2, 2), (2, 2, 2), (3, 0, 2))
    # Rows: two segments in the arms, one at the bottom: the arms close, the bottom opens.
    assert [c.segments for c in decompose(mask, axis=0)] == [((0, 0, 0), (1, 0, 0)), ((0, 3, 3), (1, 3, 3)),
                                                             ((2, 0, 3),)]


def test_cell_sweep__the_four_corners_and_alternating_lanes():
    (cell,) = decompose(np.ones((2, 3), dtype=bool), axis=1)
    assert cell.sweep(0) == [(0, 0), (1, 0), (1, 1), (0, 1), (0, 2), (1, 2)]
    assert cell.sweep(1) == [(1, 0), (0, 0), (0, 1), (1, 1), (1, 2), (0, 2)]
    assert cell.sweep(2) == [(0, 2), (1, 2), (1, 1), (0, 1), (0, 0), (1, 0)]
    assert cell.sweep(3)[0] == (1, 2)
    (rows,) = decompose(np.ones((2, 3), dtype=bool), axis=0)
    assert rows.sweep(0) == [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]


def test_cell_crosswise__the_same_tiles_in_lanes_turned_90_degrees_or_none():
    mask = ~draw("#....#", "......", "#.....", start=(1, 0)).obstacles
    (cell,) = decompose(mask, axis=0)  # rows: (0, 1..4), (1, 0..5), (2, 1..5)
    turned = cell.crosswise()
    assert turned is not None and turned.axis == 1
    assert turned.segments == ((0, 1, 1), (1, 0, 2), (2, 0, 2), (3, 0, 2), (4, 0, 2), (5, 1, 2))
    assert sorted(turned.tiles()) == sorted(cell.tiles())
    assert turned.crosswise() == cell
    # A U: one cell along columns, but its rows hold two segments each in the arms.
    (u,) = decompose(~draw(".##.", ".##.", "....").obstacles, axis=1)
    assert u.crosswise() is None


def test_decompose__bad_input_says_what_was_expected():
    with pytest.raises(ValueError, match="expected a 2-D bool array"):
        decompose(np.ones(4, dtype=bool))
    with pytest.raises(ValueError, match="expected 0 .row sweep. or 1"):
        decompose(np.ones((2, 2), dtype=bool), axis=2)
    with pytest.raises(ValueError, match="expected 0..3"):
        Cell(((0, 0, 1),), 1).sweep(4)


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 7), st.integers(1, 9), st.integers(0, 2**32 - 1), st.sampled_from([0, 1]))
def test_decompose__cells_partition_the_tiles_into_sweepable_lanes(h, w, seed, axis):
    mask = np.random.default_rng(seed).random((h, w)) < 0.7
    cells = decompose(mask, axis)
    covered = np.zeros_like(mask, dtype=np.int64)
    for cell in cells:
        lines = [line for line, _, _ in cell.segments]
        assert lines == list(range(lines[0], lines[0] + len(lines)))  # consecutive sweep lines
        for (_, a0, a1), (_, b0, b1) in zip(cell.segments, cell.segments[1:]):
            assert a0 <= b1 and b0 <= a1  # neighbouring lanes share a side
        for v in range(4):
            tiles = cell.sweep(v)
            assert len(set(tiles)) == len(tiles) == cell.size
        for r, c in cell.sweep(0):
            covered[r, c] += 1
    assert (covered == mask).all()  # every tile in exactly one cell
