"""Property tests over random maps and action sequences (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.constants import CLEAN, DELTAS, DIRTY, OBSTACLE
from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap


@st.composite
def maps(draw, max_side: int = 7) -> GridMap:
    h = draw(st.integers(1, max_side))
    w = draw(st.integers(1, max_side))
    cells = draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w))
    obstacles = np.array(cells, dtype=bool).reshape(h, w)
    r, c = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
    obstacles[r, c] = False
    return GridMap(obstacles, (int(r), int(c)), draw(st.integers(0, 7)),
                   block_corner_cutting=draw(st.booleans()))


def run(gmap: GridMap, actions: list[list[int]], seed: int = 0, **kw):
    """Step N rows (one action list each) with auto-reset off; returns per-step tensordicts."""
    env = CleaningEnv(gmap, len(actions[0]), seed=seed, max_steps=10_000,
                      block_corner_cutting=gmap.block_corner_cutting, **kw)
    td = env.reset()
    frames = [td.clone()]
    for row in actions:
        td["action"] = torch.tensor(row)
        td = env.step(td)["next"]
        frames.append(td.clone())
    return env, frames


action_lists = st.lists(st.lists(st.integers(0, 7), min_size=3, max_size=3), min_size=1, max_size=40)


@settings(max_examples=60, deadline=None)
@given(gmap=maps(), actions=action_lists)
def test_env__robot_never_on_obstacle_and_clean_stays_clean(gmap, actions):
    _, frames = run(gmap, actions)
    obstacles = torch.tensor(gmap.obstacles)
    prev = None
    for td in frames:
        r, c = td["position"][:, 0], td["position"][:, 1]
        assert not obstacles[r, c].any()
        assert (td["grid"][torch.arange(3), r, c] == CLEAN).all()
        if prev is not None:
            assert not ((prev == CLEAN) & (td["grid"] != CLEAN)).any()
        prev = td["grid"]


@settings(max_examples=60, deadline=None)
@given(gmap=maps(), actions=action_lists)
def test_env__distance_turns_and_reward_add_up(gmap, actions):
    _, frames = run(gmap, actions)
    for before, after, row in zip(frames, frames[1:], actions):
        a = torch.tensor(row)
        d = (a - before["heading"]).abs()
        turns = torch.minimum(d, 8 - d)
        assert torch.equal(after["turns"].squeeze(-1), turns)
        moved = after["position"] - before["position"]
        deltas = torch.tensor(DELTAS)[a]
        stayed = (moved == 0).all(-1)
        assert torch.equal(stayed, after["collision"].squeeze(-1))
        assert ((moved == deltas).all(-1) | stayed).all()
        expected = torch.where(stayed, 0.0, torch.where(a % 2 == 1, 0.5 * math.sqrt(2), 0.5))
        assert torch.allclose(after["distance"].squeeze(-1), expected.float())
        reward = after["tile_reward"].squeeze(-1) - 0.5 * turns
        assert torch.allclose(after["reward"].squeeze(-1), reward)
        assert torch.equal(after["heading"], a)


@settings(max_examples=60, deadline=None)
@given(gmap=maps(max_side=4), actions=action_lists)
def test_env__terminated_exactly_when_no_reachable_dirty_tile_left(gmap, actions):
    _, frames = run(gmap, actions)
    reachable = torch.tensor(gmap.reachable)
    for td in frames[1:]:
        grid = td["grid"][:, : gmap.height, : gmap.width]
        dirty = ((grid == DIRTY) & reachable).flatten(1).sum(-1)
        assert torch.equal(td["dirty_left"].squeeze(-1), dirty)
        assert torch.equal(td["terminated"].squeeze(-1), dirty == 0)
        assert not ((grid == DIRTY) & ~reachable).any()
        assert (grid[:, torch.tensor(gmap.obstacles)] == OBSTACLE).all()


@settings(max_examples=30, deadline=None)
@given(gmap=maps(), actions=action_lists, seed=st.integers(0, 2**31 - 1))
def test_env__same_seed_same_run(gmap, actions, seed):
    _, a = run(gmap, actions, seed=seed, start="random")
    _, b = run(gmap, actions, seed=seed, start="random")
    for x, y in zip(a, b):
        assert (x == y).all()
