"""The learned cleaner's observations: dirt distances, coarse maps, the move mask, the metres cost."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torchrl.envs import ActionMask, TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.transforms.ops import coverage_numba
from components.transforms.coarse_maps import CoarseMaps
from components.transforms.compose import make_transforms
from components.transforms.dirt_distance import DirtDistance
from components.transforms.distance_cost import DistanceCost
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask


def _step(env, td, action):
    td["action"] = torch.tensor([action])
    return env.step_and_maybe_reset(td)


def test_dirt_distance__wall_between_robot_and_dirt_counts_moves_around_it(drawn_map):
    # 3x4, a wall in column 1 except the bottom row: dirt at (0, 2) is 4 moves away around it.
    rows = (".#..", ".#..", "....")
    env = TransformedEnv(CleaningEnv(drawn_map(*rows), 1), DirtDistance(scale=4.0))
    grid = env.reset()["grid"].clone()
    grid[0] = torch.tensor([[1, 2, 0, 1], [1, 2, 1, 1], [1, 1, 1, 1]], dtype=torch.int8)
    out = env.transform.compute(grid, torch.tensor([[0, 0]]))[0].tolist()
    # E, NE, N, NW, W, SW blocked (+2); S (1, 0) is 3 moves away (-1); SE (1, 1) is a wall.
    assert out[:8] == [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, -1.0, 2.0]
    assert out[8] == pytest.approx(4 / (4 + 4))


def test_dirt_distance__non_square_room_rows_and_cols_not_swapped(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map(*(["......"] * 2)), 1), DirtDistance())
    grid = torch.ones((1, 2, 6), dtype=torch.int8)
    grid[0, 0, 5] = 0
    out = env.transform.compute(grid, torch.tensor([[1, 0]]))[0]
    assert out[8].item() == pytest.approx(5 / 9)  # 5 moves east (diagonals on the way)
    assert out[0].item() == -1.0 and out[1].item() == -1.0 and out[4].item() == 2.0


def test_dirt_distance__all_zeros_when_the_room_is_clean(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("..", ".."), 1), DirtDistance())
    out = env.transform.compute(torch.ones((1, 2, 2), dtype=torch.int8), torch.tensor([[0, 0]]))
    assert out.abs().sum().item() == 0.0


def test_coarse_maps__blocks_count_dirt_and_walls_outside_the_map(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("...", "..#"), 1), CoarseMaps(scales=[1], window=3))
    td = env.reset()  # start (0, 0) is clean; (1, 2) is an obstacle
    maps = td["coarse_maps"].reshape(2, 3, 3)
    assert maps[0].tolist() == [[0, 0, 0], [0, 0, 1], [0, 1, 1]]      # dirty around (0, 0)
    assert maps[1].tolist() == [[1, 1, 1], [1, 0, 0], [1, 0, 0]]      # outside is wall


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), scale=st.sampled_from([1, 3, 5]))
def test_coarse_maps__summed_area_tables_match_a_direct_count(seed, scale):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(1, 12)), int(rng.integers(1, 15))
    grid = rng.integers(0, 3, (4, h, w)).astype(np.int8)
    pos = np.stack([rng.integers(0, h, 4), rng.integers(0, w, 4)], -1).astype(np.int64)
    out = np.empty((4, 1, 2, 3, 3), np.float32)
    coverage_numba.coarse_maps_kernel(grid, pos, np.array([scale]), 3, out)
    padded = np.full((4, h + 6 * scale, w + 6 * scale), 2, np.int8)
    padded[:, 3 * scale:3 * scale + h, 3 * scale:3 * scale + w] = grid
    for i in range(4):
        for br in range(3):
            for bc in range(3):
                top = pos[i, 0] + (br - 1) * scale - scale // 2 + 3 * scale
                left = pos[i, 1] + (bc - 1) * scale - scale // 2 + 3 * scale
                block = padded[i, top:top + scale, left:left + scale]
                assert out[i, 0, 0, br, bc] == pytest.approx((block == 0).mean())
                assert out[i, 0, 1, br, bc] == pytest.approx((block == 2).mean())


def test_move_mask__corner_and_obstacle_moves_masked(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map(".#", "..", start=(1, 0)), 1), MoveMask())
    # From (1, 0): E (1, 1) and N (0, 0) free; NE (0, 1) obstacle; the rest outside.
    assert env.reset()["action_mask"].tolist() == [[True, False, True, False, False, False, False, False]]


def test_move_mask__action_mask_makes_random_actions_legal(drawn_map):
    room = generate_room(3, height=9, width=13, partitions=2, furniture_density=0.15)
    env = TransformedEnv(CleaningEnv(room, 16, max_steps=200, seed=0), make_transforms(
        [LocalTileRewards(), MoveMask(), ActionMask()]))
    check_env_specs(env)
    rollout = env.rollout(200, break_when_any_done=False)
    assert rollout["next", "collision"].sum().item() == 0


def test_distance_cost__diagonal_costs_sqrt2_times_a_straight_move(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("...", "...", "..."), 1), DistanceCost(weight=0.5))
    td = env.reset()
    out, td = _step(env, td, 0)  # east onto dirt: tile reward 0, no turn
    assert out["next", "reward"].item() == pytest.approx(-0.5)
    out, td = _step(env, td, 7)  # south-east onto dirt: one turn unit (-0.5), 0.707 m
    assert out["next", "reward"].item() == pytest.approx(-0.5 - 0.5 * 2 ** 0.5)
    assert out["next", "distance"].item() == pytest.approx(0.5 * 2 ** 0.5)  # the report is untouched


def test_dirt_progress__pays_a_move_towards_dirt_and_charges_one_away(drawn_map):
    from components.transforms.dirt_progress import DirtProgress

    # A 1x5 corridor, start (0, 0): east cleans (0, 1) (nearest dirt stays 1 move away),
    # west goes back onto clean floor (dirt now 2 moves away), east again (1 move).
    room = drawn_map(".....", start=(0, 0))
    # A non-default DirtDistance scale: DirtProgress reads it, so moves come back exact.
    env = TransformedEnv(CleaningEnv(room, 1, max_steps=20), make_transforms(
        [LocalTileRewards(7), DirtDistance(scale=8.0), DirtProgress(weight=0.5, gamma=1.0)]))
    plain = TransformedEnv(CleaningEnv(room, 1, max_steps=20),
                           make_transforms([LocalTileRewards(7), DirtDistance(scale=8.0)]))
    check_env_specs(env)
    td, ref = env.reset(), plain.reset()
    for action, expected in ((0, 0.0), (4, -0.5), (0, 0.5)):
        td = env.step(td.set("action", torch.tensor([action])))
        ref = plain.step(ref.set("action", torch.tensor([action])))
        gap = (td["next", "reward"] - ref["next", "reward"]).item()
        assert abs(gap - expected) < 1e-4, (action, gap)
        td, ref = td["next"], ref["next"]


def test_dirt_progress__without_dirt_distance_says_what_it_needs(drawn_map):
    from components.transforms.dirt_progress import DirtProgress

    env = TransformedEnv(CleaningEnv(drawn_map("....."), 1), make_transforms([LocalTileRewards(7), DirtProgress()]))
    with pytest.raises((KeyError, ValueError), match="dirt_distance"):
        env.reset()


def test_time_cost__charges_driving_and_turning_seconds(drawn_map):
    from components.transforms.time_cost import TimeCost

    env = TransformedEnv(CleaningEnv(drawn_map("...", "...", "..."), 1),
                         TimeCost(weight=0.6, speed_mps=0.25, turn_s=0.4))
    td = env.reset()
    out, td = _step(env, td, 0)  # east onto dirt: 0.5 m at 0.25 m/s = 2 s, no turn
    assert out["next", "reward"].item() == pytest.approx(-0.6 * 2.0)
    out, td = _step(env, td, 6)  # south onto dirt: two turn units (-1.0 tile reward), 2 s + 0.8 s
    assert out["next", "reward"].item() == pytest.approx(-1.0 - 0.6 * (2.0 + 0.8))
    assert out["next", "turns"].item() == 2  # the reports are untouched


def test_time_cost__weight_zero_leaves_the_reward_as_is(drawn_map):
    from components.transforms.time_cost import TimeCost

    env = TransformedEnv(CleaningEnv(drawn_map("...", "..."), 1), TimeCost(weight=0.0))
    out, _ = _step(env, env.reset(), 6)
    assert out["next", "reward"].item() == pytest.approx(-1.0)


@pytest.mark.parametrize("kwargs", [{"weight": -1.0}, {"speed_mps": 0.0}, {"turn_s": -0.1}, {"weight": True}])
def test_time_cost__bad_settings_name_the_setting(kwargs):
    from components.transforms.time_cost import TimeCost

    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=name):
        TimeCost(**kwargs)
