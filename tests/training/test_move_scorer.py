"""The learned cleaner's network: per-move patches, the mask, the checkpoint round trip."""

from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type

from components.env.constants import DELTAS
from components.env.env import CleaningEnv
from components.env.maps.generator import generate_room
from components.planners.policy import build_network
from components.training.move_scorer import MoveScorer, ScorerNetworks, _gather_index
from components.transforms.compose import make_transforms
from components.transforms.coarse_maps import CoarseMaps
from components.transforms.dirt_distance import DirtDistance
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask

OBS_DIM = 48 + 8 + 9 + 100


def cleaner_env(room, n: int, **kwargs) -> TransformedEnv:
    transforms = [LocalTileRewards(7), DirtDistance(), CoarseMaps([3, 9], 5), MoveMask()]
    return TransformedEnv(CleaningEnv(room, n, **kwargs), make_transforms(transforms))


def test_move_scorer__each_move_reads_the_patch_around_its_own_target():
    index = _gather_index(7)
    for a, (dr, dc) in enumerate(DELTAS):
        centre = index[a, 4].item()  # the middle of the 3x3 patch is the target tile
        assert divmod(centre, 7) == (3 + dr, 3 + dc)
        assert divmod(index[a, 9].item(), 7) == (3 + 2 * dr, 3 + 2 * dc)


def test_move_scorer__one_weight_set_for_all_moves_batch_shapes_kept():
    net = MoveScorer(OBS_DIM)
    assert net(torch.zeros(5, OBS_DIM)).shape == (5, 8)
    assert net(torch.zeros(2, 3, OBS_DIM)).shape == (2, 3, 8)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 500))
def test_masked_policy__never_collides_sampling_or_greedy(seed):
    room = generate_room(seed, height=(6, 14), width=(6, 14), partitions=(0, 2), furniture_density=0.2)
    env = cleaner_env(room, 4, max_steps=150, seed=seed, start="random")
    torch.manual_seed(seed)
    actor = ScorerNetworks().actor(OBS_DIM, None)  # untrained: only the mask keeps it legal
    for mode in (ExplorationType.RANDOM, ExplorationType.DETERMINISTIC):
        with torch.no_grad(), set_exploration_type(mode):
            rollout = env.rollout(150, actor, break_when_any_done=False)
        assert rollout["next", "collision"].sum().item() == 0


def test_scorer_networks__policy_spec_rebuilds_the_same_actor():
    nets = ScorerNetworks(window=7, hidden=(16, 16), context=8)
    actor = nets.actor(OBS_DIM, None)
    spec = {**nets.spec(), "obs_dim": OBS_DIM, "n_actions": 8}
    rebuilt = build_network(spec, {"actor": actor.state_dict()})
    td = TensorDict({"observation": torch.randn(6, OBS_DIM),
                     "action_mask": torch.rand(6, 8) > 0.3}, batch_size=[6])
    td["action_mask"][:, 0] = True
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(actor(td.clone())["action"], rebuilt(td.clone())["action"])


def test_move_scorer__turn_penalty_lowers_each_move_by_its_turns_from_the_heading():
    torch.manual_seed(0)
    plain, penalised = MoveScorer(OBS_DIM), MoveScorer(OBS_DIM, turn_penalty=0.5)
    penalised.load_state_dict(plain.state_dict())
    obs = torch.rand(3, OBS_DIM)
    obs[:, 48:56] = torch.nn.functional.one_hot(torch.tensor([0, 2, 5]), 8).float()  # headings E, N, SW
    gap = plain(obs) - penalised(obs)
    # From east (0): move 0 needs no turn, moves 1/7 one, 2/6 two, 3/5 three, 4 (west) four.
    assert torch.allclose(gap[0], 0.5 * torch.tensor([0.0, 1, 2, 3, 4, 3, 2, 1]))
    assert torch.allclose(gap[1], 0.5 * torch.tensor([2.0, 1, 0, 1, 2, 3, 4, 3]))
    assert gap[2, 5].item() == 0.0 and gap[2, 1].item() == 2.0


def test_move_scorer__map_cnn_reads_the_coarse_maps_as_images_and_round_trips():
    nets = ScorerNetworks(hidden=(16, 16), context=8, map_cnn=(4, 4))
    actor = nets.actor(OBS_DIM, None)
    spec = {**nets.spec(), "obs_dim": OBS_DIM}
    assert spec["map_cnn"] == [4, 4]
    rebuilt = build_network(spec, {"actor": actor.state_dict()})
    obs = torch.rand(6, OBS_DIM)
    td = TensorDict({"observation": obs, "action_mask": torch.ones(6, 8, dtype=torch.bool)}, [6])
    assert torch.equal(actor(td.clone())["logits"], rebuilt(td.clone())["logits"])
    # The CNN sees the maps: changing only a map value changes the scores.
    scorer = actor.module[0].module
    moved = obs.clone()
    moved[:, -1] += 1.0
    assert not torch.allclose(scorer(obs), scorer(moved))


def test_learned_scores_only__lifts_the_turn_penalty_inside_and_restores_it():
    from components.training.move_scorer import learned_scores_only

    actor = ScorerNetworks(hidden=(8, 8), context=4, turn_penalty=1.5).actor(OBS_DIM, None)
    scorer = actor.module[0].module
    with learned_scores_only(actor):
        assert scorer.turn_penalty == 0.0
    assert scorer.turn_penalty == 1.5
