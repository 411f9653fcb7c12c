"""Each step's grid in recycled memory, and the env contract kept: handed-out tensordicts never change."""

from __future__ import annotations

import numpy as np
import torch

from components.env.env import CleaningEnv
from components.env.grid_pool import POOL_MIN_BYTES, POOL_SIZE, GridPool
from components.env.maps.grid_map import GridMap

SIDE = 1024  # a 1 MiB grid: the pool's size, where a fresh tensor a step cost page faults


def _room(side: int = SIDE) -> GridMap:
    obstacles = np.zeros((side, side), dtype=bool)
    obstacles[3, 2:9] = True  # a wall to bump into: collisions and clean revisits too
    return GridMap(obstacles, (0, 0))


def _actions(steps: int) -> list[torch.Tensor]:
    return [torch.tensor([(t * 5 + t // 7) % 8]) for t in range(steps)]


def test_grid_pool__kept_tensordicts_views_and_arrays_keep_their_grids():
    env = CleaningEnv(_room(), 1, max_steps=10_000)
    assert env._grid.nbytes >= POOL_MIN_BYTES
    td = env.reset()
    kept, views, arrays, snapshots = [], [], [], []
    for t, action in enumerate(_actions(40)):
        td["action"] = action
        out, td = env.step_and_maybe_reset(td)
        grid = out["next", "grid"]
        snapshots.append(grid.clone())
        if t % 3 == 0:
            kept.append(out)  # a rollout or a collector keeps whole tensordicts
        elif t % 3 == 1:
            views.append(grid[0, :8])  # a view shares the storage, not the tensor object
        else:
            arrays.append(grid.numpy())  # so does a numpy array
    for t, out in zip(range(0, 40, 3), kept):
        assert torch.equal(out["next", "grid"], snapshots[t])
    for t, view in zip(range(1, 40, 3), views):
        assert torch.equal(view, snapshots[t][0, :8])
    for t, array in zip(range(2, 40, 3), arrays):
        assert np.array_equal(array, snapshots[t].numpy())


def test_grid_pool__the_same_trajectory_whether_or_not_steps_are_kept():
    played = {}
    for keep in (False, True):
        env = CleaningEnv(_room(), 1, max_steps=10_000)
        td, held, grids = env.reset(), [], []
        for action in _actions(60):
            td["action"] = action
            out, td = env.step_and_maybe_reset(td)
            grids.append(out["next", "grid"].clone())
            if keep:
                held.append(out)
        played[keep] = grids
    assert all(torch.equal(a, b) for a, b in zip(played[False], played[True]))
    changed = [int((b != a).sum()) for a, b in zip(played[False], played[False][1:])]
    assert max(changed) == 1 and min(changed) == 0  # one tile cleaned a step at most; bumps clean none


def test_grid_pool__memory_of_dropped_grids_is_reused_and_of_kept_ones_never():
    env = CleaningEnv(_room(), 1, max_steps=10_000)
    td = env.reset()
    addresses = set()
    for action in _actions(30):  # the caller lets each step's tensordict go
        td["action"] = action
        _, td = env.step_and_maybe_reset(td)
        addresses.add(td["grid"].data_ptr())
    assert len(addresses) <= POOL_SIZE
    held = []
    for action in _actions(10):
        td["action"] = action
        out, td = env.step_and_maybe_reset(td)
        held.append(out)
    assert len({out["next", "grid"].data_ptr() for out in held}) == len(held)


def test_grid_pool__a_storage_alone_keeps_its_memory_from_reuse():
    pool = GridPool()
    source = torch.ones((1, SIDE, SIDE), dtype=torch.int8)
    first = pool.copy_of(source)
    storage = first.untyped_storage()
    address = first.data_ptr()
    del first
    assert all(pool.copy_of(source).data_ptr() != address for _ in range(POOL_SIZE + 2))
    del storage
    assert any(pool.copy_of(source).data_ptr() == address for _ in range(POOL_SIZE))


def test_grid_pool__small_grids_are_plain_clones():
    pool = GridPool()
    grid = torch.zeros((512, 5, 5), dtype=torch.int8)
    copy = pool.copy_of(grid)
    assert torch.equal(copy, grid) and copy.data_ptr() != grid.data_ptr() and not pool._arrays
