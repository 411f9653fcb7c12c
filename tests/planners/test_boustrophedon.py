"""Boustrophedon decomposition as a planner: exact on a rectangle, cells around an obstacle,
every built-in and generated room cleaned with legal moves through the real env, closed loop."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from components.env.constants import CLEAN, OBSTACLE
from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.env.maps.grid_map import GridMap
from components.env.maps.rooms import BUILTIN_ROOMS, load_room
from components.evaluation.runner import evaluate_planner
from components.planners.base import PlannerContext
from components.planners.sweeps.boustrophedon import BoustrophedonPlanner
from components.planners.paths import GridGraph
from components.planners.zigzag import ZigzagPlanner
from conftest import draw

E, NE, N, NW, W, SW, S, SE = range(8)


def _run(planner, gmap: GridMap):
    cap = max(10, 50 * gmap.reachable_tiles)
    make = lambda n: CleaningEnv(gmap, n, max_steps=cap, seed=0,  # noqa: E731
                                 block_corner_cutting=gmap.block_corner_cutting)
    return evaluate_planner(planner, make, 1)


def _fresh_grid(gmap: GridMap) -> np.ndarray:
    grid = np.where(gmap.obstacles, OBSTACLE, 0).astype(np.int8)
    grid[gmap.start] = CLEAN
    return grid


# Lanes along the long side from the start corner, no first turn: 4 units per lane change.
@pytest.mark.parametrize("h,w,start,heading,rotations", [(4, 7, (0, 0), E, 12), (7, 4, (0, 0), S, 12),
                                                         (1, 6, (0, 5), W, 0), (5, 5, (4, 4), N, 16),
                                                         (3, 8, (2, 0), E, 8)])
def test_boustrophedon__empty_rectangle_is_the_zigzag_optimum(h, w, start, heading, rotations):
    gmap = GridMap(np.zeros((h, w), dtype=bool), start, heading, "rect")
    result = _run(BoustrophedonPlanner(), gmap)
    (ep,) = result.episodes
    assert ep.steps == h * w - 1 and ep.cleaned_all and ep.revisits == 0 and ep.collisions == 0
    assert ep.distance_m == pytest.approx((h * w - 1) * 0.5)
    assert ep.rotations == rotations


def test_boustrophedon__four_cells_around_a_middle_obstacle_swept_in_a_short_tour():
    gmap = draw(".........", ".........", "...###...", "...###...", ".........", start=(0, 0), heading=S)
    planner = BoustrophedonPlanner(axes=["columns"])
    plan = planner.plan_coverage(GridGraph(gmap.obstacles), _fresh_grid(gmap), (0, 0, S))
    assert plan.axis == 1 and len(plan.cells) == 4
    assert plan.cells[0][0].segments[0] == (0, 0, 4)  # the start's cell first, from the start corner
    (ep,) = _run(planner, gmap).episodes
    assert ep.cleaned_all and ep.collisions == 0
    assert ep.distance_m == pytest.approx(plan.distance_m) and ep.rotations == plan.rotations
    assert ep.distance_m <= gmap.lower_bound_m + 2.0  # 4 cells: only short transitions


def test_boustrophedon__a_flat_cell_is_swept_crosswise_with_fewer_turns():
    # Column sweep: left and right cells of 3 tall lanes, flat cells above and below the
    # obstacle (6 lanes of 2). Turning the top cell's lanes saves turns at no extra distance.
    gmap = draw(*["............"] * 2, *["...######..."] * 5, *["............"] * 2, start=(0, 0), heading=S)
    graph, grid = GridGraph(gmap.obstacles), _fresh_grid(gmap)
    straight = BoustrophedonPlanner(axes=["columns"], crosswise=False).plan_coverage(graph, grid, (0, 0, S))
    turned = BoustrophedonPlanner(axes=["columns"]).plan_coverage(graph, grid, (0, 0, S))
    assert all(v < 4 for _, v in straight.cells) and [c.segments[0] for c, v in turned.cells if v >= 4] == [(3, 0, 1)]
    assert turned.distance_m == straight.distance_m == 39.5 and (turned.rotations, straight.rotations) == (50, 68)
    # Weighing turns at 0 keeps the first shortest plan found: no reason to turn lanes.
    assert BoustrophedonPlanner(axes=["columns"], turn_weight=0).plan_coverage(graph, grid, (0, 0, S)).rotations == 68
    (ep,) = _run(BoustrophedonPlanner(axes=["columns"]), gmap).episodes
    assert ep.cleaned_all and ep.collisions == 0 and (ep.distance_m, ep.rotations) == (39.5, 50)


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_boustrophedon__cleans_every_builtin_room_no_longer_than_zigzag(name):
    room = load_room(name)
    (ep,) = _run(BoustrophedonPlanner(), room).episodes
    assert ep.cleaned_all and ep.coverage == 1.0 and not ep.capped and ep.collisions == 0
    assert ep.distance_m >= room.lower_bound_m - 1e-9
    (zigzag,) = _run(ZigzagPlanner(), room).episodes
    assert ep.distance_m <= zigzag.distance_m + 1e-9


def _generated(seed: int, bcc: bool, size: tuple[int, int] = (8, 20)) -> GridMap:
    rng = np.random.default_rng(seed)
    return generate_room(rng, height=size, width=size, partitions=(0, 5),
                         furniture_density=float(rng.uniform(0.0, 0.2)), block_corner_cutting=bcc)


@pytest.mark.parametrize("seed", range(24))
def test_boustrophedon__cleans_generated_rooms_with_legal_moves(seed):
    room = _generated(500 + seed, bcc=seed % 3 == 0)
    (ep,) = _run(BoustrophedonPlanner(room.block_corner_cutting), room).episodes
    assert ep.cleaned_all and ep.coverage == 1.0 and ep.collisions == 0 and not ep.capped, seed


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.integers(2, 10), st.integers(2, 10), st.booleans(),
       st.floats(0.0, 0.4))
def test_boustrophedon__any_small_room_is_cleaned_without_a_collision(seed, h, w, bcc, density):
    room = generate_room(seed, height=h, width=w, partitions=(0, 2), furniture_density=density,
                         min_room_size=1, door_width=1, block_corner_cutting=bcc)
    (ep,) = _run(BoustrophedonPlanner(bcc), room).episodes
    assert ep.cleaned_all and ep.collisions == 0


def test_boustrophedon__replans_when_the_robot_is_moved_off_its_plan():
    room = load_room("kitchen12x8")
    env = CleaningEnv(room, 1, max_steps=2000, seed=0)
    planner = BoustrophedonPlanner()
    td = env.reset()
    collisions, pushed = 0, False
    for step in range(2000):
        td = planner(td)
        if step == 10:  # someone else steers: the next state is not the one the plan expects
            pushed = True
            td.set("action", (td.get("action") + 2) % 8)
        nxt = env.step(td).get("next")
        collisions += int(nxt.get("collision").sum()) * (step != 10)
        td = nxt
        if td.get("done").all():
            break
    assert pushed and int(td.get("dirty_left").sum()) == 0 and collisions == 0


def test_boustrophedon__fresh_plans_are_cached_per_start_and_shared_by_rows():
    room = load_room("office16x24")
    planner = BoustrophedonPlanner()
    a = _run(planner, room).episodes
    b = _run(planner, room).episodes
    assert a == b and len(planner.plans) == 1
    (plan,) = planner.plans.values()
    assert plan.lower_bound_m == pytest.approx(room.lower_bound_m)


def test_boustrophedon__from_context_and_bad_axes():
    planner = BoustrophedonPlanner.from_context(PlannerContext(block_corner_cutting=True), axes=["rows"])
    assert planner.block_corner_cutting and planner.axes == (0,)
    with pytest.raises(ValueError, match=r"axes: expected a non-empty list of \['columns', 'rows'\]"):
        BoustrophedonPlanner(axes=["diagonal"])
    with pytest.raises(ValueError, match="axes"):
        BoustrophedonPlanner(axes=[])
    with pytest.raises(ValueError, match=r"turn_weight: expected a number >= 0 \(metres per 45-degree turn\), got -1"):
        BoustrophedonPlanner(turn_weight=-1)


def test_boustrophedon__is_a_tensordict_policy_writing_actions():
    room = load_room("empty5x5")
    env = CleaningEnv(room, 3, max_steps=100, seed=0)
    td = BoustrophedonPlanner()(env.reset())
    assert td.get("action").dtype == torch.int64 and td.get("action").shape == (3,)
