"""KnownGreedyPlanner: an online planner on the known map (issue 27's simple bar)."""

from __future__ import annotations

import torch

from components.env.constants import UNKNOWN
from components.env.env import CleaningEnv
from components.planners.known_greedy import KnownGreedyPlanner, turn_units
from tests.conftest import draw


def _play(grid_map, radius, steps=400):
    planner = KnownGreedyPlanner()
    env = planner.wrap_env(CleaningEnv(grid_map, n_envs=1, max_steps=steps, sensor_radius=radius))
    td = env.reset()
    collisions = 0
    for _ in range(steps):
        td = env.step(planner(td)).get("next")
        collisions += int(td.get("collided", torch.zeros(1)).sum()) if "collided" in td.keys() else 0
        if bool(td.get("done").all()):
            break
    return td, collisions


def test_known_greedy__turn_units_are_the_shortest_way_round():
    turns = turn_units(torch.tensor([0, 3]))
    assert turns[0].tolist() == [0, 1, 2, 3, 4, 3, 2, 1]
    assert turns[1].tolist() == [3, 2, 1, 0, 1, 2, 3, 4]


def test_known_greedy__goes_straight_while_the_tile_ahead_is_dirty():
    # Facing east in an open 3 x 6 room: the first moves keep the heading.
    room = draw("......", "......", "......", start=(1, 0), heading=0)
    planner = KnownGreedyPlanner()
    env = planner.wrap_env(CleaningEnv(room, n_envs=1, max_steps=50, sensor_radius=1))
    td = env.reset()
    actions = []
    for _ in range(4):
        td = planner(td)
        actions.append(int(td["action"]))
        td = env.step(td).get("next")
    assert actions == [0, 0, 0, 0]


def test_known_greedy__cleans_a_room_with_a_door_it_cannot_see_through():
    # Two rooms joined by a one-tile door on a non-square map; radius 1 sees nothing of the right room at the start.
    room = draw("...#....",
                "...#....",
                "........",
                "...#....", start=(0, 0), heading=0)
    td, _ = _play(room, radius=1)
    assert bool(td["terminated"].all())
    assert not bool((td["known"] == UNKNOWN).any())
    assert int((td["grid"] == 0).sum()) == 0


def test_known_greedy__never_reads_the_hidden_part_of_the_room():
    # Two rooms that differ in one tile: while both known maps agree, so do the actions.
    a = draw(".........", ".........", "........#", start=(0, 0), heading=0)
    b = draw(".........", ".........", ".........", start=(0, 0), heading=0)
    planner = KnownGreedyPlanner()
    envs = [planner.wrap_env(CleaningEnv(m, n_envs=1, max_steps=60, sensor_radius=1)) for m in (a, b)]
    tds = [env.reset() for env in envs]
    agreed = 0
    while torch.equal(tds[0]["known"], tds[1]["known"]) and agreed < 60:
        actions = [int(planner(td)["action"]) for td in tds]
        assert actions[0] == actions[1]
        tds = [env.step(td).get("next") for env, td in zip(envs, tds)]
        agreed += 1
    assert 5 < agreed < 60  # the difference came into view, later than at the start
