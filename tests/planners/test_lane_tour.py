"""The lane tour: lanes partition the room, the GTSP is exact for few lanes and valid for many,
the time-priced local search is scored exactly, and the planner cleans every reachable tile
without a collision, in no more time than boustrophedon on drawn rooms."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.env.maps.grid_map import GridMap
from components.evaluation.runner import evaluate_planner
from components.planners.base import PlannerContext
from components.planners.sweeps.boustrophedon import BoustrophedonPlanner
from components.planners.tours.lane_tour import LaneTourPlanner, plan_cost, solve_gtsp
from components.planners.tours.lanes import SINGLE, STEP_UNITS, decompose_lanes, leg_table_kernel, turn_cost_units
from components.planners.paths import GridGraph
from components.planners.tours.tour import replay
from components.planners.tours.turn_opt import improve_order, order_cost
from conftest import draw

E, NE, N, NW, W, SW, S, SE = range(8)
TURN = 3000  # 0.5 s at 0.3 m/s in length units


def _seconds(ep) -> float:
    return ep.distance_m / 0.3 + ep.rotations * 0.5


def _run(planner, gmap: GridMap):
    cap = max(10, 50 * gmap.reachable_tiles)
    make = lambda n: CleaningEnv(gmap, n, max_steps=cap, seed=0, block_corner_cutting=gmap.block_corner_cutting)  # noqa: E731
    (ep,) = evaluate_planner(planner, make, 1).episodes
    return ep


def test_turn_cost_units__half_a_second_at_the_default_speed_is_three_tenths_of_a_tile():
    assert turn_cost_units(0.3, 0.5) == TURN
    with pytest.raises(ValueError, match="speed_mps: expected a positive speed, got 0"):
        turn_cost_units(0, 0.5)
    with pytest.raises(ValueError, match="turn_s: expected a non-negative time"):
        turn_cost_units(0.3, -1.0)


def test_decompose_lanes__rows_first_then_a_corridor_as_one_column_lane():
    free = ~draw("....", "#.##", "#.##", "....").obstacles
    lanes = decompose_lanes(free, 0)
    assert lanes == [(0, ((0, 0), (0, 1), (0, 2), (0, 3))), (0, ((3, 0), (3, 1), (3, 2), (3, 3))),
                     (1, ((1, 1), (2, 1)))]
    singles = decompose_lanes(~draw(".#.", "#.#").obstacles, 1)
    assert [axis for axis, _ in singles] == [SINGLE] * 3
    with pytest.raises(ValueError, match="first_axis: expected 0 \\(rows\\) or 1 \\(columns\\), got 2"):
        decompose_lanes(free, 2)


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 1))
def test_decompose_lanes__every_free_tile_in_exactly_one_straight_lane(seed, axis):
    free = np.random.default_rng(seed).random((7, 9)) < 0.7
    lanes = decompose_lanes(free, axis)
    tiles = [t for _, run in lanes for t in run]
    assert sorted(tiles) == sorted(map(tuple, np.argwhere(free).tolist()))
    for ax, run in lanes:
        if ax != SINGLE:
            steps = {(b[0] - a[0], b[1] - a[1]) for a, b in zip(run, run[1:])}
            assert len(run) >= 2 and steps == {(0, 1) if ax == 0 else (1, 0)}


def _brute_gtsp(start, cost, cluster) -> int:
    k = int(cluster.max()) + 1
    groups = [np.flatnonzero(cluster == c) for c in range(k)]
    return min(plan_cost(start, cost, [int(n) for n in nodes])
               for p in itertools.permutations(range(k)) for nodes in itertools.product(*(groups[c] for c in p)))


@settings(max_examples=15, deadline=None)
@given(st.integers(1, 4), st.integers(0, 2**32 - 1))
def test_solve_gtsp__few_clusters_are_exact(k, seed):
    rng = np.random.default_rng(seed)
    cluster = np.repeat(np.arange(k), rng.integers(1, 4, k))
    n = cluster.shape[0]
    start, cost = rng.integers(0, 100, n), rng.integers(0, 100, (n, n))
    nodes = solve_gtsp(start, cost, cluster)
    assert sorted(int(cluster[v]) for v in nodes) == list(range(k))
    assert plan_cost(start, cost, nodes) == _brute_gtsp(start, cost, cluster)


def test_solve_gtsp__many_clusters_by_lkh_one_node_each_and_a_planted_path_found():
    # 12 clusters of two nodes; node 2c of cluster c leads cheaply to node 2(c+1): the path 0, 2, 4, ...
    k = 12
    cluster = np.repeat(np.arange(k), 2)
    cost = np.full((2 * k, 2 * k), 50, dtype=np.int64)
    for c in range(k - 1):
        cost[2 * c, 2 * c + 2] = 1
    start = np.full(2 * k, 50, dtype=np.int64)
    start[0] = 0
    nodes = solve_gtsp(start, cost, cluster)
    assert nodes == [2 * c for c in range(k)]


def test_solve_gtsp__bad_arrays_name_what_was_expected():
    with pytest.raises(ValueError, match="expected start \\[N\\], cost \\[N, N\\], cluster \\[N\\]"):
        solve_gtsp(np.zeros(3), np.zeros((2, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="expected non-negative costs"):
        solve_gtsp(np.zeros(2), -np.ones((2, 2)), np.array([0, 1]))
    with pytest.raises(ValueError, match="cluster: expected every cluster of 0..2 used"):
        solve_gtsp(np.zeros(2), np.zeros((2, 2)), np.array([0, 2]))


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(0, 7))
def test_improve_order__never_worse_and_its_cost_is_the_followed_paths_cleaning_time(seed, heading):
    room = generate_room(seed % 1000, height=(5, 9), width=(5, 9), furniture_density=0.15)
    graph = GridGraph(room.obstacles)
    tiles = graph.reachable_from(room.start)
    legs = leg_table_kernel(graph.table, STEP_UNITS, np.int64(TURN), tiles)
    first = int(np.flatnonzero(tiles == graph.flat(room.start))[0])
    rest = np.random.default_rng(seed).permutation([i for i in range(len(tiles)) if i != first])
    order = np.concatenate([[first], rest]).astype(np.int64)
    new, actions = improve_order(graph, tiles, order, heading, TURN, kicks=30, legs=legs)
    assert new[0] == first and sorted(new.tolist()) == list(range(len(tiles)))
    assert order_cost(new, *legs, heading, TURN) <= order_cost(order, *legs, heading, TURN)
    metres, turns = replay(graph, (*room.start, heading), actions)
    units = metres / 0.5 * 10000 + turns * TURN  # the time in length units, as the search scores it
    assert units == pytest.approx(order_cost(new, *legs, heading, TURN), abs=1e-3 * len(actions) + 1)


def test_lane_tour__an_empty_rectangle_is_swept_in_long_lanes():
    # 4 rows of 9: rows first (3 lane changes of 2 quarter turns each) beats 9 columns.
    room = GridMap(np.zeros((4, 9), dtype=bool), (0, 0), E, "rect")
    ep = _run(LaneTourPlanner(), room)
    assert ep.cleaned_all and ep.collisions == 0
    assert ep.distance_m == pytest.approx(35 * 0.5) and ep.rotations == 12


ROOMS = {
    "corridor": draw("........", "###.####", "###.####", "........", start=(0, 0), heading=E),
    "pillars": draw("........", ".#..#...", "........", "...#..#.", "........", start=(2, 3), heading=N),
    "two_rooms": draw(".....#....", ".....#....", "..........", ".....#....", start=(0, 9), heading=W),
    "diagonal_rule": draw("..#..", ".#...", ".....", start=(0, 0), heading=S, block_corner_cutting=True),
}


@pytest.mark.parametrize("name", sorted(ROOMS))
def test_lane_tour__cleans_every_reachable_tile_without_collision_and_no_slower_than_boustrophedon(name):
    room = ROOMS[name]
    lane = _run(LaneTourPlanner(room.block_corner_cutting), room)
    bous = _run(BoustrophedonPlanner(room.block_corner_cutting), room)
    assert lane.cleaned_all and lane.coverage == 1.0 and lane.collisions == 0 and not lane.capped
    assert _seconds(lane) <= _seconds(bous) + 1e-6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lane_tour__cleans_generated_rooms_and_its_plan_reports_the_episode(seed):
    room = generate_room(seed, height=(8, 14), width=(8, 14), partitions=(0, 2), furniture_density=0.15)
    planner = LaneTourPlanner(seeds=["rows", "columns", "tour", "boustrophedon"], kicks=20)
    ep = _run(planner, room)
    (plan,) = planner.plans.values()
    assert ep.cleaned_all and ep.collisions == 0
    assert plan.distance_m == pytest.approx(ep.distance_m) and plan.rotations == ep.rotations
    assert plan.seconds == pytest.approx(_seconds(ep)) and plan.seed in LaneTourPlanner.SEEDS


def test_lane_tour__settings_are_checked_and_it_is_built_from_a_context():
    with pytest.raises(ValueError, match="seeds: expected a non-empty list of"):
        LaneTourPlanner(seeds=["diagonal"])
    with pytest.raises(ValueError, match="kicks: expected an integer >= 0, got -1"):
        LaneTourPlanner(kicks=-1)
    with pytest.raises(ValueError, match="n_near: expected an integer >= 1, got 0"):
        LaneTourPlanner(n_near=0)
    planner = LaneTourPlanner.from_context(PlannerContext(block_corner_cutting=True), seeds=["rows"])
    assert planner.block_corner_cutting and planner.seeds == ["rows"]
