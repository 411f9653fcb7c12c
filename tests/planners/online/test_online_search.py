"""The known-map search of the online planners: over known free tiles only, priced in cleaning time."""

from __future__ import annotations

import numpy as np

from components.env.constants import CLEAN, DIRTY, OBSTACLE, UNKNOWN
from components.env.maps.generator import generate_room
from components.planners.online.lane_window import costs, nearest_lanes
from components.planners.online.search import DIRTY_TARGET, UNKNOWN_TARGET, Scratch, nearest_path, open_neighbours
from components.planners.paths import GridGraph
from components.planners.tours.lane_tour import lane_nodes
from components.planners.tours.lanes import STEP_UNITS, cost_matrix_kernel, decompose_lanes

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


def test_nearest_path__edge_cost_prefers_the_rim_of_the_dirty_region():
    k = known("c..",
              "c..",
              "c..")
    # Facing east from (1, 0): straight on is the middle tile (3 open neighbours), the
    # diagonal north-east a rim tile (2 open, the wall above); a tile of travel an open
    # neighbour outweighs the diagonal's extra length and turn.
    assert nearest_path(k, (1, 0, 0), Scratch(), targets=DIRTY_TARGET, turn_units=TURN) == [0]
    assert nearest_path(k, (1, 0, 0), Scratch(), targets=DIRTY_TARGET, turn_units=TURN,
                        edge_weight=1.0) == [1]
    assert open_neighbours(k, 1, 1) == 3 and open_neighbours(k, 0, 2) == 2 and open_neighbours(k, 1, 0) == 1


def test_bounded_costs__equal_the_full_cost_matrix_on_generated_rooms():
    for seed in range(4):
        gmap = generate_room(np.random.default_rng(seed), height=14, width=19, partitions=(2, 3),
                             furniture_density=0.1, name="g")
        graph = GridGraph(gmap.obstacles, seed % 2 == 1)
        lanes = decompose_lanes(~gmap.obstacles, seed % 2)
        start = graph.flat(tuple(np.argwhere(~gmap.obstacles)[0])) * 8 + seed
        nodes = lane_nodes(graph, lanes, TURN, start)
        sources = np.concatenate([[start], nodes.exit_state]).astype(np.int64)
        full = cost_matrix_kernel(graph.table, STEP_UNITS, np.int64(TURN), sources, nodes.entry_tile,
                                  nodes.entry_add)
        assert np.array_equal(costs(graph.table, TURN, sources, nodes), full)
        # The window keeps the lanes cheapest to reach, in the decomposition's order.
        near = nearest_lanes(graph.table, TURN, start, nodes, 5)
        per_lane = [min(full[0, j] for j in np.flatnonzero(nodes.cluster == i)) for i in range(len(lanes))]
        assert len(near) == 5 and all(lane in lanes for lane in near)
        assert max(per_lane[lanes.index(lane)] for lane in near) <= sorted(per_lane)[4]
