"""Honesty of every input on the known map, and DNUT against an independent reference (hypothesis).

Honesty: a policy's input may depend only on what the robot has seen. Changing tiles no
row has seen (nor felt with its bumper) must leave the known map and every input as they
were, at every step.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torchrl.envs import TransformedEnv

from components.env.constants import DELTAS, DIRTY, OBSTACLE, UNKNOWN
from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap
from components.env.sensor.known_map import move_open
from components.transforms.coarse_maps import CoarseMaps
from components.transforms.compose import make_transforms
from components.transforms.dirt_distance import DirtDistance
from components.transforms.full_grid import FullGridObservation
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask
from components.transforms.nearest_dirty import NearestDirty

sensors = st.tuples(st.integers(1, 4), st.sampled_from(["lidar", "euclidean", "chebyshev"]))


@st.composite
def maps(draw, max_side: int = 8) -> GridMap:
    """A random room (sides 1..max_side), its start free, either diagonal rule."""
    h, w = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    obstacles = np.array(draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w)), dtype=bool).reshape(h, w)
    r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
    obstacles[r, c] = False
    return GridMap(obstacles, (r, c), draw(st.integers(0, 7)), block_corner_cutting=draw(st.booleans()))


def every_input() -> list:
    return [LocalTileRewards(window=5), NearestDirty("path", "step"), NearestDirty("euclidean", "bounded"),
            FullGridObservation(), DirtDistance(), CoarseMaps(scales=[1, 3], window=3), MoveMask()]


def play(gmap: GridMap, actions: np.ndarray, radius: int, metric: str) -> list:
    base = CleaningEnv(gmap, actions.shape[1], max_steps=10_000, block_corner_cutting=gmap.block_corner_cutting,
                       sensor_radius=radius, sensor_metric=metric)
    env = TransformedEnv(base, make_transforms(every_input(), keep_parts=True))
    td = env.reset()
    frames = [td.clone()]
    for a in actions:
        td["action"] = torch.from_numpy(a)
        td = env.step(td)["next"]
        frames.append(td.clone())
    return frames


#: What the robot knows or senses, and every input computed from it.
HONEST_KEYS = ("known", "known_done", "position", "heading", "collision", "turns", "distance", "observation",
               "action_mask")


@settings(max_examples=50, deadline=None)
@given(gmap=maps(max_side=8), seed=st.integers(0, 2**31 - 1), sensor=sensors)
def test_honesty__changing_unseen_tiles_changes_no_input(gmap, seed, sensor):
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 8, size=(25, 3))
    first = play(gmap, actions, *sensor)
    h, w = gmap.height, gmap.width
    never = (first[-1]["known"][:, :h, :w] == UNKNOWN).all(dim=0).numpy()  # known only grows
    flip = never & (rng.random((h, w)) < 0.5)
    if not flip.any():
        return
    other = GridMap(gmap.obstacles ^ flip, gmap.start, gmap.heading, "changed", gmap.block_corner_cutting)
    second = play(other, actions, *sensor)
    for a, b in zip(first, second):
        for key in HONEST_KEYS:
            assert torch.equal(a[key], b[key]), key


def reference_target(known: np.ndarray, pos: tuple[int, int], block: bool):
    """(row, col, moves) of the nearest known dirty tile over known free tiles, else of the
    nearest frontier target; ties by row, then col; None when neither exists. Pure Python."""
    h, w = known.shape
    dist = np.full((h, w), -1)
    dist[pos] = 0
    queue, fronts = deque([pos]), []
    while queue:
        r, c = queue.popleft()
        for a, (dr, dc) in enumerate(DELTAS):
            nr, nc = r + dr, c + dc
            if not move_open(known, r, c, a, block):
                continue
            if known[nr, nc] == UNKNOWN:
                fronts.append((dist[r, c] + 1, nr, nc))
            elif dist[nr, nc] < 0:
                dist[nr, nc] = dist[r, c] + 1
                queue.append((nr, nc))
    dirty = [(dist[r, c], r, c) for r, c in zip(*np.nonzero((known == DIRTY) & (dist >= 0)))]
    best = min(dirty or fronts, default=None)
    return None if best is None else (int(best[1]), int(best[2]), int(best[0]))


@settings(max_examples=40, deadline=None)
@given(gmap=maps(max_side=8), seed=st.integers(0, 2**31 - 1), sensor=sensors)
def test_dnut__known_map_targets_match_the_reference_on_both_backends(gmap, seed, sensor):
    actions = np.random.default_rng(seed).integers(0, 8, size=(12, 4))
    base = CleaningEnv(gmap, 4, max_steps=10_000, block_corner_cutting=gmap.block_corner_cutting,
                       sensor_radius=sensor[0], sensor_metric=sensor[1], start="random", seed=seed)
    td = base.reset()
    for a in actions:
        td["action"] = torch.from_numpy(a)
        td = base.step(td)["next"]
    grid, pos, map_id = td["known"], td["position"], td["map_id"]
    for encoding in ("raw", "bounded", "step"):
        outs = [NearestDirty("path", encoding, backend=b, in_keys=["known", "position", "map_id"],
                             block_corner_cutting=gmap.block_corner_cutting)._compute(grid, pos, map_id)
                for b in ("numba", "torch")]
        assert torch.equal(outs[0], outs[1]), encoding
        if encoding == "raw":
            for i in range(4):
                want = reference_target(grid[i].numpy(), tuple(pos[i].tolist()), gmap.block_corner_cutting)
                got = outs[0][i].tolist()
                assert got == ([0.0, 0.0] if want is None else [want[0] - pos[i, 0].item(),
                                                                  want[1] - pos[i, 1].item()])
        if encoding == "bounded":
            for i in range(4):
                want = reference_target(grid[i].numpy(), tuple(pos[i].tolist()), gmap.block_corner_cutting)
                if want is not None:
                    assert math.isclose(outs[0][i, 2].item(), want[2] / (want[2] + 2.0), rel_tol=1e-6)
    euclid = [NearestDirty("euclidean", "raw", backend=b, in_keys=["known", "position", "map_id"],
                           block_corner_cutting=gmap.block_corner_cutting)._compute(grid, pos, map_id)
              for b in ("numba", "torch")]
    assert torch.equal(euclid[0], euclid[1])
    assert not (grid == OBSTACLE).all()
