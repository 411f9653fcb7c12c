"""MaskablePPO's policy with this project's MoveScorer for the logits: the same actor, masked as ours."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn
from torchrl.envs import ActionMask, TransformedEnv

from components.env.env import CleaningEnv
from components.peers.numpy_batched import NumpyBatchedEnv
from components.training.move_scorer import MoveScorer
from components.transforms.compose import make_transforms
from components.transforms.dirt_distance import DirtDistance
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask
from conftest import draw

pytest.importorskip("stable_baselines3")
pytest.importorskip("sb3_contrib")

from sb3_contrib import MaskablePPO  # noqa: E402

from components.peers.logits_policy import LogitsNetPolicy  # noqa: E402
from components.peers.sb3_vec_env import CleaningVecEnv  # noqa: E402


def _venv() -> CleaningVecEnv:
    env = TransformedEnv(CleaningEnv(draw("....#", ".#...", "...#.", "#...."), 8, seed=0, max_steps=9,
                                     start="random"),
                         make_transforms([LocalTileRewards(7), DirtDistance(), MoveMask(), ActionMask()]))
    return CleaningVecEnv(NumpyBatchedEnv(env, mask_key="action_mask"))


def _model(venv: CleaningVecEnv, pi: list[int] | None = None) -> MaskablePPO:
    kwargs = {"net_arch": {"pi": pi or [], "vf": [16, 16]}, "activation_fn": nn.ReLU, "ortho_init": False,
              "logits_net": lambda d: MoveScorer(d, 7, (8, 8), 4)}
    return MaskablePPO(LogitsNetPolicy, venv, n_steps=4, batch_size=16, n_epochs=1, device="cpu", seed=0,
                       policy_kwargs=kwargs)


def test_logits_policy__the_scorer_gives_the_logits_as_they_are_masked_like_ours():
    venv = _venv()
    model = _model(venv)
    policy = model.policy
    assert isinstance(policy.action_net, MoveScorer)
    optimised = {id(p) for group in policy.optimizer.param_groups for p in group["params"]}
    assert {id(p) for p in policy.action_net.parameters()} <= optimised
    assert optimised == {id(p) for p in policy.parameters()}
    obs = venv.reset()
    masks = venv.env_method("action_masks")
    with torch.no_grad():
        dist = policy.get_distribution(torch.as_tensor(obs), np.stack(masks))
        logits = policy.action_net(torch.as_tensor(obs))
    mask = torch.as_tensor(np.stack(masks))
    assert (~mask).any()
    got = dist.distribution.logits
    # Masked moves get probability 0; the legal ones keep the scorer's logits up to the softmax's shift.
    assert torch.all(dist.distribution.probs[~mask] == 0)
    legal = torch.where(mask, logits, torch.tensor(-torch.inf))
    torch.testing.assert_close(got[mask], torch.log_softmax(legal, -1)[mask])


def test_logits_policy__maskable_ppo_learns_and_never_picks_a_masked_move():
    venv = _venv()
    model = _model(venv)
    before = [p.detach().clone() for p in model.policy.action_net.parameters()]
    model.learn(total_timesteps=64)
    assert model.num_timesteps == 64
    assert any(not torch.equal(a, b) for a, b in zip(before, model.policy.action_net.parameters()))
    buf = model.rollout_buffer
    picked = buf.action_masks.reshape(-1, 8)[np.arange(buf.actions.size), buf.actions.reshape(-1).astype(int)]
    assert np.all(picked == 1.0)


def test_logits_policy__actor_layers_are_refused():
    with pytest.raises(ValueError, match="net_arch"):
        _model(_venv(), pi=[32])
