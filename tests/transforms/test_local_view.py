"""TL: the 8 neighbours in action order (Fig. 7), wider windows, both backends."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from components.transforms.local_view import LocalTileRewards, window_offsets

EMPTY_5X5 = (".....",) * 5


def test_local_view__corner_neighbours_match_fig_7_walls_read_minus_2(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map(*EMPTY_5X5), 1), LocalTileRewards())
    td = env.reset()
    # E, NE, N, NW, W, SW, S, SE from the top-left corner: walls -2, dirty 0.
    assert td["local_rewards"].tolist() == [[0, -2, -2, -2, -2, -2, 0, 0]]
    assert td["heading_onehot"].tolist() == [[1, 0, 0, 0, 0, 0, 0, 0]]
    for a in (0, 4):  # east, then back west: (0, 1) is clean now
        td["action"] = torch.tensor([a])
        _, td = env.step_and_maybe_reset(td)
    assert td["local_rewards"].tolist() == [[-1, -2, -2, -2, -2, -2, 0, 0]]
    assert td["heading_onehot"].argmax(-1).tolist() == [4]


def test_local_view__reads_the_env_reward_table(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("...", "..."), 1, reward_dirty=1.0, reward_obstacle=-5.0),
                         LocalTileRewards())
    assert env.reset()["local_rewards"].tolist() == [[1, -5, -5, -5, -5, -5, 1, 1]]


def test_local_view__corner_cutting_blocks_diagonals_past_obstacles(drawn_map):
    rows = ("...", ".#.", "...")
    for block, se in ((False, 0.0), (True, -2.0)):
        env = TransformedEnv(CleaningEnv(drawn_map(*rows, start=(0, 1), block_corner_cutting=block), 1,
                                         block_corner_cutting=block), LocalTileRewards())
        values = env.reset()["local_rewards"][0].tolist()
        assert values[5] == se and values[7] == se  # SW and SE pass the obstacle at (1, 1)
        assert values[6] == -2.0


def test_local_view__window_5_puts_action_neighbours_first():
    offsets = window_offsets(5)
    assert offsets.shape == (24, 2)
    assert offsets[:8].tolist() == [[0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0], [1, 1]]
    assert offsets[8].tolist() == [-2, -2] and offsets[-1].tolist() == [2, 2]


def test_local_view__numba_and_torch_agree_on_a_rollout(drawn_map):
    gmap = drawn_map("....#.", ".#....", "...#..", "#.....")
    outs = []
    for backend in ("numba", "torch"):
        env = TransformedEnv(CleaningEnv(gmap, 8, start="random", seed=3, block_corner_cutting=True),
                             LocalTileRewards(5, backend=backend))
        torch.manual_seed(0)
        outs.append(env.rollout(30, break_when_any_done=False))
    for key in ("local_rewards", "heading_onehot"):
        assert torch.equal(outs[0]["next", key], outs[1]["next", key])
    assert outs[0]["local_rewards"].shape == (8, 30, 24)


def test_local_view__no_heading_option_drops_the_key(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("...",), 2), LocalTileRewards(heading=False))
    td = env.reset()
    assert "heading_onehot" not in td.keys() and td["local_rewards"].shape == (2, 8)
    check_env_specs(env)


@pytest.mark.parametrize("kwargs", [{"window": 4}, {"window": 1}, {"backend": "jax"}, {"out_keys": ["a"]}])
def test_local_view__bad_arguments_raise(kwargs):
    with pytest.raises(ValueError, match="expected"):
        LocalTileRewards(**kwargs)


@pytest.mark.parametrize("n", [1, 64])
@pytest.mark.parametrize("window", [3, 5])
def test_local_view__specs_pass_check_env_specs(drawn_map, n, window):
    env = TransformedEnv(CleaningEnv(drawn_map("....#", "..#..", "....."), n), LocalTileRewards(window))
    check_env_specs(env)
