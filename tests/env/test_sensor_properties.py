"""Property tests of the known map over random rooms and action sequences (hypothesis)."""

from __future__ import annotations

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.constants import CLEAN, DELTAS, OBSTACLE, UNKNOWN
from components.env.env import CleaningEnv
from components.env.sensor.known_map import robot_knows_done
from components.env.sensor.rays import footprint, ray_path
from test_env_properties import action_lists, maps, run

sensors = st.tuples(st.integers(1, 4), st.sampled_from(["lidar", "euclidean", "chebyshev"]))


def play(gmap, actions, radius, metric):
    return run(gmap, actions, seed=5, start="random", sensor_radius=radius, sensor_metric=metric)[1]


def lidar_view(grid: np.ndarray, pos, radius: int, metric: str, strict: bool) -> np.ndarray:
    """The known map of a start pose straight from the definition: each ray to a footprint
    tile shows the tiles it meets up to and including the first obstacle (outside the map
    counts as one and stops it)."""
    h, w = grid.shape
    out = np.full((h, w), UNKNOWN, dtype=np.int8)
    for target in footprint(radius, metric).tolist():
        for step in ray_path(*target, strict) + [(tuple(target),)]:
            cells = [(pos[0] + a, pos[1] + b) for a, b in step]
            inside = [(r, c) for r, c in cells if 0 <= r < h and 0 <= c < w]
            for r, c in inside:
                out[r, c] = grid[r, c]
            if len(inside) < len(cells) or any(grid[r, c] == OBSTACLE for r, c in inside):
                break
    return out


@settings(max_examples=60, deadline=None)
@given(gmap=maps(), sensor=sensors)
def test_sensor__start_view_is_what_the_rays_show(gmap, sensor):
    td = play(gmap, [[0, 0, 0]], *sensor)[0]
    for i in range(3):
        pos = td["position"][i].tolist()
        want = lidar_view(td["grid"][i].numpy(), pos, *sensor, gmap.block_corner_cutting)
        assert np.array_equal(td["known"][i].numpy(), want)


@settings(max_examples=60, deadline=None)
@given(gmap=maps(), actions=action_lists, sensor=sensors)
def test_sensor__known_map_is_the_grid_where_seen_and_only_grows(gmap, actions, sensor):
    frames = play(gmap, actions, *sensor)
    prev = None
    for td in frames:
        known, grid = td["known"], td["grid"]
        seen = known != UNKNOWN
        assert torch.equal(known[seen], grid[seen])
        rows = torch.arange(3)
        assert (known[rows, td["position"][:, 0], td["position"][:, 1]] == CLEAN).all()
        if prev is not None:
            assert not (prev & ~seen).any()
        prev = seen


@settings(max_examples=60, deadline=None)
@given(gmap=maps(max_side=5), actions=action_lists, sensor=sensors)
def test_sensor__known_done_is_its_definition_and_implies_terminated(gmap, actions, sensor):
    frames = play(gmap, actions, *sensor)
    radius, metric = sensor
    sees_neighbours = metric == "chebyshev" or radius >= 2
    for td in frames:
        done = td["known_done"].squeeze(-1)
        for i in range(3):
            want = robot_knows_done(td["known"][i].numpy(), tuple(td["position"][i].tolist()),
                                    gmap.block_corner_cutting)
            assert bool(done[i]) == want
        left = td["dirty_left"].squeeze(-1)
        assert not (done & (left > 0)).any()
        if sees_neighbours:
            assert torch.equal(done, left == 0)


def bumped(grid: np.ndarray, pos, action: int, strict: bool):
    """The tile a blocked move drove into, if an obstacle inside the grid blocked it first."""
    h, w = grid.shape
    dr, dc = DELTAS[action]
    r, c = pos[0] + dr, pos[1] + dc
    if not (0 <= r < h and 0 <= c < w) or grid[r, c] != OBSTACLE:
        return None
    if strict and dr and dc and OBSTACLE in (grid[pos[0], c], grid[r, pos[1]]):
        return None
    return r, c


@settings(max_examples=40, deadline=None)
@given(gmap=maps(max_side=6), actions=action_lists, sensor=sensors)
def test_sensor__known_map_is_every_view_from_every_tile_stood_on_and_every_bump(gmap, actions, sensor):
    frames = play(gmap, actions, *sensor)
    strict = gmap.block_corner_cutting
    for i in range(3):
        seen = np.zeros(frames[0]["grid"][i].shape, dtype=bool)
        for t, td in enumerate(frames):
            grid = td["grid"][i].numpy()
            seen |= lidar_view(grid, td["position"][i].tolist(), *sensor, strict) != UNKNOWN
            if t and td["collision"][i].item():
                hit = bumped(grid, frames[t - 1]["position"][i].tolist(), actions[t - 1][i], strict)
                if hit is not None:
                    seen[hit] = True
            assert np.array_equal(td["known"][i].numpy(), np.where(seen, grid, UNKNOWN))
