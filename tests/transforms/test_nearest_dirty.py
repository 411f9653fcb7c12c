"""DNUT: the chosen tile against an independent BFS, every implementation against each other."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.constants import DELTAS, DIRTY, OBSTACLE
from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap
from components.transforms.nearest_dirty import NearestDirty


def bfs_distances(grid: np.ndarray, start: tuple[int, int], block_corner_cutting: bool) -> np.ndarray:
    """Moves from ``start`` to every tile under the SPEC's rules (-1: unreachable); pure Python."""
    h, w = grid.shape
    dist = np.full((h, w), -1)
    dist[start] = 0
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in DELTAS:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or grid[nr, nc] == OBSTACLE or dist[nr, nc] >= 0:
                continue
            if block_corner_cutting and dr and dc and OBSTACLE in (grid[r, nc], grid[nr, c]):
                continue
            dist[nr, nc] = dist[r, c] + 1
            queue.append((nr, nc))
    return dist


def expected_target(grid: np.ndarray, pos: tuple[int, int], metric: str, block: bool):
    """(row, col, distance) of the nearest dirty tile, ties by row then col; None if none."""
    rows, cols = np.nonzero(grid == DIRTY)
    if metric == "path":
        dist = bfs_distances(grid, pos, block)[rows, cols].astype(float)
        keep = dist >= 0
        rows, cols, dist = rows[keep], cols[keep], dist[keep]
    else:
        dist = np.hypot(rows - pos[0], cols - pos[1])
    if rows.size == 0:
        return None
    best = min(zip(dist, rows, cols))
    return int(best[1]), int(best[2]), float(best[0])


@st.composite
def scenes(draw):
    """A non-square map with obstacles, a batch of partly cleaned grids and robot tiles."""
    h = draw(st.integers(2, 9))
    w = draw(st.integers(2, 9).filter(lambda v: v != h))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    obstacles = rng.random((h, w)) < draw(st.floats(0.0, 0.4))
    start = (int(rng.integers(h)), int(rng.integers(w)))
    obstacles[start] = False
    block = draw(st.booleans())
    gmap = GridMap(obstacles, start, 0, "hyp", block)
    n = 6
    env = CleaningEnv(gmap, n, start="random", block_corner_cutting=block, seed=seed)
    td = env.reset()
    grid, pos = td["grid"].clone(), td["position"].clone()
    clean = torch.from_numpy(rng.random((n, h, w)) < draw(st.floats(0.0, 1.0)))
    grid[(grid == DIRTY) & clean] = 1
    return env, grid, pos, td["map_id"], block


def _check(transform, env, grid, pos, map_id, block):
    tenv = TransformedEnv(env, transform)  # the transform holds its env by a weak reference
    out = tenv.transform._compute(grid, pos, map_id)
    for i in range(grid.shape[0]):
        p = (int(pos[i, 0]), int(pos[i, 1]))
        exp = expected_target(grid[i].numpy(), p, transform.metric, block)
        if exp is None:
            assert out[i].abs().sum() == 0
            continue
        er, ec, ed = exp
        dr, dc = er - p[0], ec - p[1]
        if transform.encoding == "raw":
            assert out[i].tolist() == [dr, dc]
        else:
            norm = math.hypot(dr, dc)
            assert out[i].tolist() == pytest.approx([dr / norm, dc / norm, ed / (ed + 2.0)], abs=1e-6)
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes(), metric=st.sampled_from(["path", "euclidean"]),
       encoding=st.sampled_from(["raw", "bounded"]))
def test_nearest_dirty__equals_independent_bfs_on_random_maps(scene, metric, encoding):
    env, grid, pos, map_id, block = scene
    outs = []
    for backend in ("numba", "torch"):
        for table_max_bytes in (2**30, 0):  # tables, then the BFS fallback
            t = NearestDirty(metric, encoding, backend=backend, table_max_bytes=table_max_bytes)
            outs.append(_check(t, env, grid, pos, map_id, block))
    for out in outs[1:]:
        assert torch.equal(out, outs[0])


def test_nearest_dirty__no_dirty_tile_left_reads_zeros(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("..", "#."), 1), NearestDirty(encoding="bounded"))
    td = env.reset()
    assert td["nearest_dirty"][0].tolist() == pytest.approx([0.0, 1.0, 1 / 3])
    for a in (0, 6):
        td["action"] = torch.tensor([a])
        out, td = env.step_and_maybe_reset(td)
    assert out["next", "terminated"].item()
    assert out["next", "nearest_dirty"].tolist() == [[0.0, 0.0, 0.0]]


def test_nearest_dirty__path_goes_around_a_wall_where_euclidean_does_not(drawn_map):
    gmap = drawn_map("..#.", "..#.", "..#.", "..#.", "....", start=(0, 1))
    for metric, expected in (("euclidean", [0.0, 2.0]), ("path", [3.0, -1.0])):
        env = TransformedEnv(CleaningEnv(gmap, 1), NearestDirty(metric))
        td = env.reset()
        grid = td["grid"].clone()
        grid[grid == DIRTY] = 1
        grid[0, 0, 3] = grid[0, 3, 0] = DIRTY  # 2 tiles away behind the wall, 3 moves away
        out = env.transform._compute(grid, td["position"], td["map_id"])
        assert out.tolist() == [expected]


def test_nearest_dirty__batch_shape_n_t_via_forward(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("....", ".#.."), 3), NearestDirty())
    rollout = env.rollout(5)
    t = NearestDirty()
    t.forward(rollout)  # detached: BFS fallback
    assert torch.equal(rollout["nearest_dirty"], env.transform.forward(rollout.clone())["nearest_dirty"])
    assert rollout["nearest_dirty"].shape == (3, 5, 2)


@pytest.mark.parametrize("kwargs", [{"metric": "manhattan"}, {"encoding": "unit"}, {"distance_scale": 0},
                                    {"backend": "cuda"}])
def test_nearest_dirty__bad_arguments_raise(kwargs):
    with pytest.raises(ValueError, match="expected"):
        NearestDirty(**kwargs)


@pytest.mark.parametrize("n", [1, 64])
@pytest.mark.parametrize("encoding", ["raw", "bounded"])
def test_nearest_dirty__specs_pass_check_env_specs(drawn_map, n, encoding):
    env = TransformedEnv(CleaningEnv(drawn_map("....#", "..#..", "....."), n), NearestDirty(encoding=encoding))
    check_env_specs(env)


def expected_step(grid: np.ndarray, pos: tuple[int, int], block: bool) -> list[float] | None:
    """The ``step`` encoding by hand: the first move onto a shortest path to the nearest dirty tile,
    the one closest in angle to the straight line, then the lowest action; pure Python."""
    target = expected_target(grid, pos, "path", block)
    if target is None:
        return None
    tr, tc, d = target
    back = bfs_distances(grid, (tr, tc), block)  # the move rule is symmetric between free tiles
    h, w = grid.shape
    best, best_score = None, -math.inf
    for a, (dr, dc) in enumerate(DELTAS):
        nr, nc = pos[0] + dr, pos[1] + dc
        if not (0 <= nr < h and 0 <= nc < w) or grid[nr, nc] == OBSTACLE:
            continue
        if block and dr and dc and OBSTACLE in (grid[pos[0], nc], grid[nr, pos[1]]):
            continue
        score = (dr * (tr - pos[0]) + dc * (tc - pos[1])) / math.hypot(dr, dc)
        if back[nr, nc] == d - 1 and score > best_score:
            best, best_score = (dr, dc), score
    return [float(best[0]), float(best[1]), d / (d + 2.0)]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes())
def test_nearest_dirty__step_is_the_first_move_of_a_shortest_path(scene):
    env, grid, pos, map_id, block = scene
    outs = []
    for backend in ("numba", "torch"):
        for table_max_bytes in (2**30, 0):  # tables, then the BFS fallback
            tenv = TransformedEnv(env, NearestDirty("path", "step", backend=backend,
                                                    table_max_bytes=table_max_bytes))
            outs.append(tenv.transform._compute(grid, pos, map_id))
    for i in range(grid.shape[0]):
        exp = expected_step(grid[i].numpy(), (int(pos[i, 0]), int(pos[i, 1])), block)
        if exp is None:
            assert outs[0][i].abs().sum() == 0
        else:
            assert outs[0][i].tolist() == pytest.approx(exp, abs=1e-6)
    for out in outs[1:]:
        assert torch.equal(out, outs[0])


def test_nearest_dirty__step_leads_around_a_wall_the_offset_points_through(drawn_map):
    gmap = drawn_map("..#.", "..#.", "..#.", "..#.", "....", start=(0, 1))
    env = TransformedEnv(CleaningEnv(gmap, 1), NearestDirty("path", "step"))
    td = env.reset()
    grid = td["grid"].clone()
    grid[grid == DIRTY] = 1
    grid[0, 0, 3] = DIRTY  # 2 tiles east behind the wall, 8 moves around it
    out = env.transform._compute(grid, td["position"], td["map_id"])
    assert out[0].tolist() == pytest.approx([1.0, 0.0, 8 / 10])  # south first, not east into the wall


def test_nearest_dirty__step_needs_the_path_metric():
    with pytest.raises(ValueError, match="expected metric='path'"):
        NearestDirty("euclidean", "step")


def test_nearest_dirty__step_specs_pass_check_env_specs(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("....#", "..#..", "....."), 8), NearestDirty(encoding="step"))
    check_env_specs(env)
