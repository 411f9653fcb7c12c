"""Behaviour cloning: demonstrations are the planner's own actions; cloning fits them."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import TransformedEnv

from components.env.env import CleaningEnv
from components.evaluation.runner import evaluate_planner
from components.planners.zigzag import ZigzagPlanner
from components.training.imitation.behaviour_cloning import CloneConfig, clone_policy, collect_demonstrations
from components.training.move_scorer import ScorerNetworks
from components.transforms.coarse_maps import CoarseMaps
from components.transforms.compose import make_transforms
from components.transforms.dirt_distance import DirtDistance
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask


def _env(room, n=1):
    stack = [LocalTileRewards(7), DirtDistance(), CoarseMaps([3, 9], 5), MoveMask()]
    return TransformedEnv(CleaningEnv(room, n, max_steps=200), make_transforms(stack))


def test_collect_demonstrations__holds_each_step_of_the_planners_episode(drawn_map):
    room = drawn_map("......", "..#...", "......", "......")  # 4x6, non-square
    demos = collect_demonstrations(_env(room), ZigzagPlanner())
    episode = evaluate_planner(ZigzagPlanner(), lambda n: CleaningEnv(room, n, max_steps=200), 1)
    assert demos.batch_size[0] == episode.summary()["steps"]
    assert set(demos.keys()) == {"observation", "action_mask", "action"}
    # Every demonstrated action is a legal move.
    assert demos["action_mask"].gather(-1, demos["action"].unsqueeze(-1)).all()


def test_clone_policy__fits_a_planner_on_its_own_room(drawn_map):
    room = drawn_map(*(["......"] * 5))
    demos = collect_demonstrations(_env(room, 2), ZigzagPlanner())
    torch.manual_seed(0)
    actor = ScorerNetworks(hidden=(32, 32), context=16).actor(165, None)
    result = clone_policy(actor, demos, CloneConfig(epochs=60, batch_size=64, lr=3e-3))
    assert result["accuracy"] >= 0.95


def test_clone_config__refuses_bad_settings():
    with pytest.raises(ValueError, match="epochs: expected a positive integer"):
        CloneConfig(epochs=0)
