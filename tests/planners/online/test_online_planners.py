"""The online planners on hand-drawn and generated rooms: what each does, and that each finishes."""

from __future__ import annotations

import numpy as np
import pytest

from components.env.env import CleaningEnv
from components.env.maps.suites import suite_rooms
from components.evaluation.runner import run_episodes
from components.planners.online.bastar import BAStarPlanner
from components.planners.online.frontier import FrontierPlanner
from components.planners.online.lane_replan import ReplanningLaneTourPlanner
from tests.conftest import draw

PLANNERS = {"frontier": FrontierPlanner, "bastar": BAStarPlanner, "lane_replan": ReplanningLaneTourPlanner}


def _episode(planner, room, radius=1, metric="lidar", n=1, **env):
    episodes, path = run_episodes(planner, CleaningEnv(room, n, max_steps=50 * room.reachable_tiles + 50,
                                                       sensor_radius=radius, sensor_metric=metric, **env))
    return episodes, [tuple(s) for s in path]


@pytest.mark.parametrize("name", sorted(PLANNERS))
@pytest.mark.parametrize("radius", [1, 4])
def test_online_planner__cleans_every_smoke_room_without_a_collision(name, radius):
    rooms = suite_rooms("smoke")
    env = CleaningEnv(list(rooms), len(rooms), max_steps=3000, sensor_radius=radius)
    episodes, _ = run_episodes(PLANNERS[name](), env)
    assert all(e.cleaned_all and e.collisions == 0 for e in episodes)


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_online_planner__euclidean_radius_one_finishes_diagonal_pockets(name):
    # (0, 2) is reachable only diagonally from (1, 1), and at Euclidean radius 1 no diagonal is seen.
    room = draw("..#.",
                "....",
                "#...", start=(2, 1))
    room_2 = draw(".#..", "#.##", "....", start=(2, 0))
    for gmap in (room, room_2):
        episodes, _ = _episode(PLANNERS[name](), gmap, radius=1, metric="euclidean")
        assert episodes[0].cleaned_all


def test_bastar__sweeps_an_empty_room_in_north_south_lanes():
    room = draw("....", "....", "....", start=(2, 0), heading=2)
    episodes, path = _episode(BAStarPlanner(), room)
    assert [p[:2] for p in path] == [(2, 0), (1, 0), (0, 0), (0, 1), (1, 1), (2, 1), (2, 2), (1, 2), (0, 2),
                                     (0, 3), (1, 3), (2, 3)]
    assert episodes[0].rotations == 3 * 4  # two quarter turns a lane change, none in a lane


def test_bastar__rows_axis_sweeps_east_west_lanes():
    room = draw("....", "....", start=(0, 0))
    _, path = _episode(BAStarPlanner(axis="rows"), room)
    assert [p[:2] for p in path] == [(0, 0), (0, 1), (0, 2), (0, 3), (1, 3), (1, 2), (1, 1), (1, 0)]


def test_bastar__backtracks_to_the_region_left_behind_an_obstacle():
    room = draw(".....",
                ".###.",
                ".....", start=(2, 2), heading=0)
    episodes, path = _episode(BAStarPlanner(viet_order=True), room)
    assert episodes[0].cleaned_all and episodes[0].collisions == 0
    # Viet's order: north is blocked, south too, so east first; the west part is a backtrack.
    assert path[1][:2] == (2, 3)


def test_frontier__goes_to_the_nearest_known_dirty_tile_first():
    room = draw("......", start=(0, 2), heading=0)
    _, path = _episode(FrontierPlanner(), room)
    assert [p[1] for p in path] == [2, 3, 4, 5, 4, 3, 2, 1, 0]  # east to the wall, then back for what is left


def test_lane_replan__sweeps_a_known_room_in_lanes_and_replans_as_it_grows():
    room = draw(*["." * 12] * 6, start=(0, 0))
    planner = ReplanningLaneTourPlanner()
    episodes, path = _episode(planner, room, radius=4)
    assert episodes[0].cleaned_all and episodes[0].collisions == 0
    assert episodes[0].steps == 6 * 12 - 1  # no tile entered twice
    assert planner.plans_made > 1


@pytest.mark.parametrize("name", sorted(PLANNERS))
def test_online_planner__without_a_sensor_reads_the_whole_grid(name):
    room = suite_rooms("smoke")[0]
    episodes, _ = run_episodes(PLANNERS[name](), CleaningEnv(room, 1, max_steps=3000))
    assert episodes[0].cleaned_all and episodes[0].collisions == 0


@pytest.mark.parametrize("kwargs,message", [
    ({"axis": "diagonal"}, "axis: expected one of"),
])
def test_bastar__refuses_bad_settings(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BAStarPlanner(**kwargs)


@pytest.mark.parametrize("kwargs,message", [
    ({"seeds": ["zigzag"]}, "seeds: expected a non-empty list of"),
    ({"replan_every": 0}, r"replan_every: expected an integer >= 1"),
    ({"solver": "exact"}, "solver: expected one of"),
    ({"horizon": 0}, r"horizon: expected an integer >= 1"),
])
def test_lane_replan__refuses_bad_settings(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ReplanningLaneTourPlanner(**kwargs)


def test_online_planner__is_deterministic_and_forgets_rows_on_reset():
    room = suite_rooms("smoke")[1]
    planner = FrontierPlanner()
    first, _ = _episode(planner, room, radius=2)
    again, _ = _episode(planner, room, radius=2)
    assert first == again and planner.deterministic and np.isfinite(first[0].distance_m)
