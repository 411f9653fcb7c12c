"""Shortest paths under the env's move rules: the move table, (metres, turns) plans, pair lengths.

Maps are non-square so a row/col mix-up shows.
"""

from __future__ import annotations

import numpy as np
import pytest

from components.env.constants import DELTAS
from components.planners.paths import DIAGONAL_UNITS, STRAIGHT_UNITS, GridGraph, move_table
from conftest import draw

E, NE, N, NW, W, SW, S, SE = range(8)


def _graph(*rows: str, bcc: bool = False) -> GridGraph:
    return GridGraph(draw(*rows).obstacles, bcc)


def _walk(graph: GridGraph, start: tuple[int, int], actions: list[int]) -> tuple[int, int]:
    tile = start
    for a in actions:
        nxt = graph.step(graph.flat(tile), a)
        assert nxt >= 0, f"plan moves into a blocked tile from {tile} heading {a}"
        tile = graph.tile(nxt)
    return tile


def test_move_table__walls_obstacles_and_both_diagonal_rules():
    # 3x4:  . . . .
    #       . # . .
    #       . . . .
    obstacles = draw("....", ".#..", "....").obstacles
    table = move_table(obstacles).reshape(3, 4, 8)
    assert table[0, 0, N] == -1 and table[0, 0, W] == -1  # wall
    assert table[0, 0, E] == 1 and table[0, 0, S] == 4
    assert table[0, 0, SE] == -1  # (1, 1) is the obstacle
    assert table[0, 2, SW] == -1
    assert table[1, 2, W] == -1
    assert table[0, 3, SW] == 1 * 4 + 2
    assert (table[1, 1] == -1).all()  # nothing leaves an obstacle
    assert table[0, 2, S] == 6
    assert table[2, 0, NE] == -1  # target (1, 1) is the obstacle
    # Diagonals past the obstacle's corner: allowed by default, blocked without corner cutting.
    assert table[0, 1, SW] == 4 and table[0, 1, SE] == 6 and table[2, 1, NE] == 6
    strict = move_table(obstacles, block_corner_cutting=True).reshape(3, 4, 8)
    assert strict[0, 1, SW] == -1 and strict[0, 1, SE] == -1 and strict[2, 1, NE] == -1
    assert strict[0, 3, SW] == 6 and strict[0, 2, SE] == 7
    assert strict[2, 0, E] == 9


def test_move_table__matches_deltas_on_an_empty_room():
    table = move_table(np.zeros((2, 5), dtype=bool)).reshape(2, 5, 8)
    for a, (dr, dc) in enumerate(DELTAS):
        r, c = 0 + (1 if dr < 0 else 0), 2
        assert table[r, c, a] == (r + dr) * 5 + (c + dc)


def test_plan__prefers_the_straight_tile_over_a_diagonal_one():
    g = _graph("...", "...", "...")
    targets = np.zeros((3, 3), dtype=bool)
    targets[2, 2] = True  # diagonal, 0.71 m
    targets[1, 0] = True  # straight, 0.5 m, but behind (4 turns from east)
    assert g.plan(targets, (1, 1), E) == [W]


def test_plan__ties_go_to_fewer_turns_first_turn_included():
    g = _graph("......", "......")
    targets = np.zeros((2, 6), dtype=bool)
    targets[0, 1] = targets[0, 3] = True  # from (0, 2): W and E both 0.5 m
    assert g.plan(targets, (0, 2), E) == [E]
    assert g.plan(targets, (0, 2), W) == [W]
    assert g.plan(targets, (0, 2), NW) == [W]  # 1 unit vs 3


def test_plan__equal_length_paths_pick_the_one_with_fewer_turns():
    # From (0, 0) facing east to (1, 2): E, SE (1 turn) or SE, E (1 + 1 turns).
    g = _graph("...", "...")
    target = np.zeros((2, 3), dtype=bool)
    target[1, 2] = True
    assert g.plan(target, (0, 0), E) == [E, SE]
    assert g.plan(target, (0, 0), SE) == [SE, E]


def test_plan__goes_around_obstacles_and_returns_nothing_when_unreachable():
    # 4x5 with a wall; the target is behind it.
    rows = (".#...", ".#.#.", ".#.#.", "...#.")
    g = _graph(*rows)
    target = np.zeros((4, 5), dtype=bool)
    target[0, 2] = True
    plan = g.plan(target, (0, 0), E)
    assert _walk(g, (0, 0), plan) == (0, 2)
    assert plan == [S, S, SE, NE, N, N]  # 4 straight + 2 diagonal moves: 3.41 tiles
    cut = _graph(".#...", ".#...", ".#...")
    tgt = np.zeros((3, 5), dtype=bool)
    tgt[0, 4] = True
    assert cut.plan(tgt, (0, 0), E) == []


def test_plan__without_corner_cutting_takes_the_long_way():
    rows = ("..", "#.")
    target = np.zeros((2, 2), dtype=bool)
    target[1, 1] = True
    assert _graph(*rows).plan(target, (0, 0), E) == [SE]
    strict = _graph(*rows, bcc=True)
    assert strict.plan(target, (0, 0), E) == [E, S]


def test_plan__one_graph_reused_for_many_searches_answers_as_a_fresh_one():
    # plan() reuses its scratch arrays: every search, found, unreachable or with no target
    # at all, must leave them as it found them, so the next answer is a fresh graph's.
    rows = ("......#....", "..##..#.#..", "..#...#.#..", "......#.#..", "###.###.#..", ".........#.")
    rng = np.random.default_rng(3)
    for bcc in (False, True):
        reused = _graph(*rows, bcc=bcc)
        free = [divmod(int(f), 11) for f in np.flatnonzero(~reused.obstacles.reshape(-1))]
        for k in range(300):
            targets = rng.random((6, 11)) < (0.0 if k % 50 == 0 else rng.choice([0.01, 0.05, 0.3]))
            start, heading = free[rng.integers(len(free))], int(rng.integers(8))
            assert reused.plan(targets, start, heading) == _graph(*rows, bcc=bcc).plan(targets, start, heading)
        (dist, prev, _), = reused._scratch
        assert (dist == np.iinfo(np.int64).max).all() and (prev == -1).all()
    walled = _graph(".#...", ".#...")
    target = np.zeros((2, 5), dtype=bool)
    target[0, 4] = True
    assert walled.plan(target, (0, 0), E) == []  # unreachable: the whole left side searched
    target[1, 0] = True
    assert walled.plan(target, (0, 0), E) == [S]


def test_plan_to__a_neighbour_is_the_direct_move_and_the_start_is_empty():
    g = _graph("....", "....", "....")
    assert g.plan_to((1, 2), (1, 1), W) == [E]
    assert g.plan_to((2, 2), (1, 1), W) == [SE]
    assert g.plan_to((1, 1), (1, 1), W) == []
    plan = g.plan_to((0, 3), (2, 0), E)
    assert _walk(g, (2, 0), plan) == (0, 3)
    assert len(plan) == 3


def test_pair_distances__symmetric_exact_and_minus_one_when_unreachable():
    g = _graph("....#.", "....#.")  # 2x6, column 5 cut off
    tiles = np.array([g.flat(t) for t in [(0, 0), (0, 3), (1, 3), (1, 5)]])
    d = g.pair_distances(tiles)
    assert (d == d.T).all()
    assert d[0, 1] == 3 * STRAIGHT_UNITS
    assert d[0, 2] == 2 * STRAIGHT_UNITS + DIAGONAL_UNITS
    assert d[0, 3] == -1 and d[3, 3] == 0
    assert list(g.reachable_from((0, 0))) == [0, 1, 2, 3, 6, 7, 8, 9]
    with pytest.raises(ValueError, match="expected a free tile"):
        g.reachable_from((0, 4))
