"""The cell order: exact for few cells (checked against brute force), a valid and improved order
for many, clear errors for bad cost arrays."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.planners.sweeps.cell_tour import EXACT_MAX_CELLS, _exact_kernel, _greedy_order, _viterbi, order_cells


def _costs(k: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.integers(0, 50, 4 * k), rng.integers(0, 50, (4 * k, 4 * k)), rng.integers(0, 20, 4 * k)


def _total(order: list[tuple[int, int]], start, cost, node, nv: int = 4) -> int:
    nodes = [nv * c + v for c, v in order]
    return int(start[nodes[0]] + sum(cost[a, b] for a, b in zip(nodes, nodes[1:])) + node[nodes].sum())


def _brute_force(k: int, start, cost, node, nv: int = 4) -> int:
    return min(_total(list(zip(p, v)), start, cost, node, nv)
               for p in itertools.permutations(range(k)) for v in itertools.product(range(nv), repeat=k))


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_order_cells__few_cells_are_ordered_optimally(k, seed):
    start, cost, node = _costs(k, seed)
    order = order_cells(start, cost, node)
    assert sorted(c for c, _ in order) == list(range(k))
    assert _total(order, start, cost, node) == _brute_force(k, start, cost, node)


@settings(max_examples=10, deadline=None)
@given(st.integers(1, 3), st.integers(0, 2**32 - 1))
def test_order_cells__eight_variants_a_cell_with_ruled_out_ones(k, seed):
    # Two lane directions a cell (8 variants); a huge node cost rules a variant out.
    start, cost, node = _costs(2 * k, seed)  # 8k nodes
    node[4:8] = 10**12  # cell 0 has no crosswise lanes
    order = order_cells(start, cost, node, variants=8)
    assert sorted(c for c, _ in order) == list(range(k)) and dict(order)[0] < 4
    assert _total(order, start, cost, node, 8) == _brute_force(k, start, cost, node, 8)


def test_order_cells__the_corner_is_chosen_by_the_costs():
    # Two cells; only cell 1's corner 3 is cheap to reach from the start, and from its exit
    # only cell 0's corner 2.
    start, cost, node = np.full(8, 100), np.full((8, 8), 100), np.zeros(8, dtype=np.int64)
    start[4 + 3] = 1
    cost[4 + 3, 2] = 1
    assert order_cells(start, cost, node) == [(1, 3), (0, 2)]


def _cells_in_a_plane(k: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cells with 4 corners near a centre, Manhattan travel; a corner's exit is another corner."""
    rng = np.random.default_rng(seed)
    corners = np.repeat(rng.integers(0, 100, (k, 2)), 4, axis=0) + rng.integers(-5, 6, (4 * k, 2))
    exits = np.roll(corners.reshape(k, 4, 2), 1, axis=1).reshape(-1, 2)
    travel = np.abs(exits[:, None, :] - corners[None, :, :]).sum(-1)
    return np.abs(corners - 50).sum(-1), travel, rng.integers(0, 3, 4 * k)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_order_cells__many_cells_visit_each_once_and_find_the_optimum_of_small_rooms(seed):
    k = EXACT_MAX_CELLS + 2  # past the exact limit: local search with kicks
    start, cost, node = (a.astype(np.int64) for a in _cells_in_a_plane(k, seed))
    order = order_cells(start, cost, node)
    assert sorted(c for c, _ in order) == list(range(k))
    exact = _exact_kernel(start, cost, node, k, 4)
    assert _total(order, start, cost, node) == _total([(n // 4, n % 4) for n in exact], start, cost, node)
    greedy = _greedy_order(start, cost, node, k, 4)
    assert _total(order, start, cost, node) < _viterbi(greedy, start, cost, node, np.empty(k, dtype=np.int64), 4)


def test_order_cells__bad_costs_say_what_was_expected():
    start, cost, node = _costs(2, 0)
    with pytest.raises(ValueError, match=r"expected start_cost \[4K\]"):
        order_cells(start[:7], cost, node)
    with pytest.raises(ValueError, match=r"expected start_cost \[3K\]"):
        order_cells(start, cost, node, variants=3)
    with pytest.raises(ValueError, match="variants: expected a positive integer"):
        order_cells(start, cost, node, variants=0)
    with pytest.raises(ValueError, match="expected non-negative costs"):
        order_cells(start, -cost, node)
    assert order_cells(np.zeros(0), np.zeros((0, 0)), np.zeros(0)) == []
