"""The original PPO input: (x, y, r) of every tile, the robot's tile marked."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from components.transforms.full_grid import FullGridObservation


def test_full_grid__size_75_on_5x5_and_147_on_7x7(drawn_map):
    for side, size in ((5, 75), (7, 147)):
        env = TransformedEnv(CleaningEnv(drawn_map(*(["." * side] * side)), 2), FullGridObservation())
        assert env.reset()["full_grid"].shape == (2, size)
        assert env.observation_spec["full_grid"].shape == (2, size)


def test_full_grid__triples_hold_coordinates_and_tile_rewards(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("...", ".#."), 1), FullGridObservation())
    td = env.reset()
    td["action"] = torch.tensor([0])  # east to (0, 1): (0, 0) is clean now
    _, td = env.step_and_maybe_reset(td)
    triples = td["full_grid"].reshape(2, 3, 3)
    assert triples[..., 0].tolist() == [[0.0, 0.5, 1.0], [0.0, 0.5, 1.0]]  # x = col / (W - 1)
    assert triples[..., 1].tolist() == [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]  # y = row / (H - 1)
    assert triples[..., 2].tolist() == [[-1.0, 1.0, 0.0], [0.0, -2.0, 0.0]]  # robot tile reads +1


def test_full_grid__raw_coordinates_option(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("....",), 1), FullGridObservation(normalize=False))
    assert env.reset()["full_grid"].reshape(4, 3)[:, 0].tolist() == [0.0, 1.0, 2.0, 3.0]


@pytest.mark.parametrize("n", [1, 64])
def test_full_grid__specs_pass_check_env_specs(drawn_map, n):
    check_env_specs(TransformedEnv(CleaningEnv(drawn_map("...#", "...."), n), FullGridObservation()))
