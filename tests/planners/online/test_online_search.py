"""The known-map search of the online planners: over known free tiles only, priced in cleaning time."""

from __future__ import annotations

import numpy as np

from components.env.constants import CLEAN, DIRTY, OBSTACLE, UNKNOWN
from components.planners.online.search import DIRTY_TARGET, UNKNOWN_TARGET, Scratch, nearest_path

D, C, O, U = DIRTY, CLEAN, OBSTACLE, UNKNOWN
TURN = 3000  # 0.5 s a 45-degree turn at 0.3 m/s, in path units


def known(*rows: str) -> np.ndarray:
    codes = {".": D, "c": C, "#": O, "?": U}
    return np.array([[codes[ch] for ch in row] for row in rows], dtype=np.int8)


def test_nearest_path__runs_over_known_free_tiles_only():
    k = known("c?c.",
              "cccc")
    # (0, 3) is dirty; the straight way east passes the unknown (0, 1): it goes round below.
    path = nearest_path(k, (0, 0, 0), Scratch(), targets=DIRTY_TARGET, turn_units=TURN)
    assert path and path[-1] in (0, 1)
    r, c = 0, 0
    deltas = {0: (0, 1), 1: (-1, 1), 6: (1, 0), 7: (1, 1), 2: (-1, 0)}
    for a in path:
        r, c = r + deltas[a][0], c + deltas[a][1]
        assert k[r, c] != U
    assert (r, c) == (0, 3)


def test_nearest_path__an_unknown_tile_is_only_ever_a_last_move():
    k = known("cc?",
              "###")
    assert nearest_path(k, (0, 0, 0), Scratch(), targets=DIRTY_TARGET, turn_units=TURN) == []
    assert nearest_path(k, (0, 0, 0), Scratch(), targets=UNKNOWN_TARGET, turn_units=TURN) == [0, 0]


def test_nearest_path__prices_turns_so_straight_ahead_wins_a_tie():
    k = known("...",
              ".c.",
              "...")
    # Facing north, every neighbour is one move away: the tile ahead costs no turn.
    assert nearest_path(k, (1, 1, 2), Scratch(), targets=DIRTY_TARGET, turn_units=TURN) == [2]
    assert nearest_path(k, (1, 1, 6), Scratch(), targets=DIRTY_TARGET, turn_units=TURN) == [6]


def test_nearest_path__corner_rule_needs_known_free_side_tiles():
    k = known("c?",
              "#.")
    # Default rule: the diagonal is blocked only by its target.
    assert nearest_path(k, (0, 0, 0), Scratch(), targets=DIRTY_TARGET, turn_units=TURN) == [7]
    # No corner cutting: a known obstacle or an unknown side tile rules the diagonal out.
    assert nearest_path(k, (0, 0, 0), Scratch(), targets=DIRTY_TARGET, turn_units=TURN,
                        block_corner_cutting=True) == []


def test_nearest_path__restores_its_scratch_for_the_next_search():
    k = known("c...", "....", "...c")
    scratch = Scratch()
    first = nearest_path(k, (0, 0, 0), scratch, targets=DIRTY_TARGET, turn_units=TURN)
    dist, prev, _ = scratch.get(k.shape)
    assert (dist == dist.max()).all() and (prev == -1).all()
    assert nearest_path(k, (0, 0, 0), scratch, targets=DIRTY_TARGET, turn_units=TURN) == first == [0]
