"""Honesty of the online planners: a tile the robot has not seen cannot change what it does.

Each example plays a random room with a range sensor, picks a step ``k``, changes a random
set of the tiles still unknown at ``k`` (free to obstacle and back) and plays the changed
room again with a fresh planner: every action until a changed tile first comes into view
must be the same. A planner that read ``"grid"`` (or ``"dirty_left"``, a count of the
truth) would see the change at once.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from components.env.constants import UNKNOWN
from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.env.maps.grid_map import GridMap
from components.planners.online.bastar import BAStarPlanner
from components.planners.online.frontier import FrontierPlanner
from components.planners.online.lane_replan import ReplanningLaneTourPlanner



class GridReader(ReplanningLaneTourPlanner):
    """A dishonest lane tour: it reads the true grid as its known map. (A frontier planner that
    read it would not be caught: with a footprint that holds the 8 neighbours, the nearest
    dirty tile is always next to a tile stood on, so always seen.)"""

    def forward(self, tensordict):
        return super().forward(tensordict.exclude("known"))


PLANNERS = {"frontier": FrontierPlanner, "bastar": BAStarPlanner, "lane_replan": ReplanningLaneTourPlanner,
            "cheat": GridReader}
HONEST = sorted(set(PLANNERS) - {"cheat"})


def play(room: GridMap, planner_name: str, radius: int, metric: str,
         limit: int) -> tuple[list[int], list[np.ndarray], list[tuple[int, int]]]:
    """The actions of one episode, the known map and the position each was chosen on."""
    env = CleaningEnv(room, 1, max_steps=limit, sensor_radius=radius, sensor_metric=metric)
    planner = PLANNERS[planner_name]()
    td = env.reset()
    actions, knowns, where = [], [], []
    while not bool(td["done"].any()):
        knowns.append(td["known"][0].numpy().copy())
        where.append(tuple(int(v) for v in td["position"][0]))
        td = planner(td)
        actions.append(int(td["action"][0]))
        td = env.step(td).pop("next")
    return actions, knowns, where


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), planner=st.sampled_from(HONEST),
       sensor=st.sampled_from([(1, "lidar"), (4, "lidar"), (2, "euclidean"), (1, "euclidean")]),
       share=st.floats(0.0, 0.9), flips=st.integers(0, 2**31 - 1), far=st.sampled_from([0, 5]))
def test_online_planners__unseen_tiles_change_no_action_before_they_come_into_view(seed, planner, sensor, share,
                                                                                     flips, far):
    view, actions, again = _changed_run(seed, planner, sensor, share, flips, far)
    n = min(view, len(actions), len(again))
    assert actions[:n] == again[:n]


def test_honesty_check__catches_a_planner_that_reads_the_grid():
    caught = 0
    for seed in range(6):
        view, actions, again = _changed_run(seed, "cheat", (1, "lidar"), 0.0, seed, far=5)
        n = min(view, len(actions), len(again))
        caught += actions[:n] != again[:n]
    assert caught >= 3


def _changed_run(seed: int, planner: str, sensor: tuple[int, str], share: float, flips: int,
                 far: int = 0) -> tuple[int, list[int], list[int]]:
    """Play a room, change tiles unseen at a step (at least ``far`` tiles from the robot then),
    play again: (the first step one of them shows, both runs' actions)."""
    rng = np.random.default_rng(seed)
    room = generate_room(rng, height=(6, 12), width=(6, 12), partitions=(0, 2), furniture_density=(0.0, 0.2))
    limit = 30 * room.reachable_tiles
    actions, knowns, where = play(room, planner, *sensor, limit)
    k = int(share * len(actions))
    unseen = np.argwhere(knowns[k] == UNKNOWN)
    unseen = unseen[np.abs(unseen - np.array(where[k])).max(axis=1) >= far]
    if len(unseen) == 0:
        return len(actions), actions, actions
    pick = np.random.default_rng(flips).random(len(unseen)) < 0.5
    pick[np.random.default_rng(flips).integers(len(unseen))] = True
    obstacles = room.obstacles.copy()
    for r, c in unseen[pick]:
        obstacles[r, c] = not obstacles[r, c]
    changed = GridMap(obstacles, room.start, room.heading, "changed")
    again, _, _ = play(changed, planner, *sensor, limit)
    mask = np.zeros(room.obstacles.shape, dtype=bool)
    mask[tuple(unseen[pick].T)] = True
    # The first decision taken on a known map that shows a changed tile.
    view = next((i for i, known in enumerate(knowns) if (known[mask] != UNKNOWN).any()), len(knowns))
    assert view >= k
    return view, actions, again


@pytest.mark.parametrize("name", HONEST)
def test_online_planners__never_read_the_grid_when_the_env_has_a_sensor(name):
    room = generate_room(7, height=9, width=11, partitions=1, furniture_density=0.1)
    env = CleaningEnv(room, 2, max_steps=2000, sensor_radius=2)
    td = env.reset()
    td["grid"] = torch.full_like(td["grid"], 2)  # a grid full of obstacles: it must not matter
    td["dirty_left"] = torch.zeros_like(td["dirty_left"])
    out = PLANNERS[name]()(td.clone())
    plain = PLANNERS[name]()(env.reset())
    assert torch.equal(out["action"], plain["action"])
