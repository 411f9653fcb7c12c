"""The peers' masks of legal moves are the env's own ``action_mask``, step for step (MaskablePPO reads them)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchrl.envs import ActionMask, TransformedEnv

from components.env.env import CleaningEnv
from components.peers.numpy_batched import NumpyBatchedEnv
from components.transforms.compose import make_transforms
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask
from conftest import draw

ROOM = ("....#", ".#...", "...#.", "#....")


def _env(seed: int = 0) -> TransformedEnv:
    return TransformedEnv(CleaningEnv(draw(*ROOM), 6, seed=seed, max_steps=7, start="random"),
                          make_transforms([LocalTileRewards(7), MoveMask(), ActionMask()]))


def _legal(rng: np.random.Generator, mask: np.ndarray) -> np.ndarray:
    return np.array([rng.choice(np.flatnonzero(row)) for row in mask])


def test_numpy_env__masks_are_the_envs_own_step_for_step():
    ref, view = _env(), NumpyBatchedEnv(_env(), mask_key="action_mask")
    td = ref.reset()
    view.reset()
    rng = np.random.default_rng(0)
    saw_done = saw_blocked = 0
    for _ in range(40):
        masks = view.action_masks()
        np.testing.assert_array_equal(masks, td["action_mask"].numpy())  # after a done: the reset state's
        assert masks.dtype == bool and masks.shape == (6, 8)
        saw_blocked += int((~masks).sum())
        actions = _legal(rng, masks)
        td["action"] = torch.as_tensor(actions)
        stepped, td = ref.step_and_maybe_reset(td)
        out = view.step(actions)
        np.testing.assert_array_equal(out.obs, td["observation"].numpy())
        saw_done += len(out.done_rows)
    assert saw_done > 0 and saw_blocked > 0


def test_numpy_env__masks_need_a_mask_key_and_a_reset():
    with pytest.raises(KeyError, match="mask_key"):
        NumpyBatchedEnv(_env(), mask_key="legal")
    with pytest.raises(ValueError, match="mask_key"):
        NumpyBatchedEnv(_env(), mask_key="observation")
    with pytest.raises(ValueError, match="mask_key=None"):
        NumpyBatchedEnv(_env()).action_masks()
    with pytest.raises(RuntimeError, match="reset"):
        NumpyBatchedEnv(_env(), mask_key="action_mask").action_masks()


def test_sb3_vec_env__maskable_ppo_reads_the_envs_masks():
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("sb3_contrib")
    from sb3_contrib.common.maskable.utils import get_action_masks, is_masking_supported

    from components.peers.sb3_vec_env import CleaningVecEnv

    ref, venv = _env(), CleaningVecEnv(NumpyBatchedEnv(_env(), mask_key="action_mask"))
    assert is_masking_supported(venv) and not is_masking_supported(CleaningVecEnv(NumpyBatchedEnv(_env())))
    td = ref.reset()
    venv.reset()
    rng = np.random.default_rng(1)
    for _ in range(20):
        masks = get_action_masks(venv)
        np.testing.assert_array_equal(masks, td["action_mask"].numpy())
        np.testing.assert_array_equal(np.stack(venv.env_method("action_masks", indices=[4, 1])), masks[[4, 1]])
        actions = _legal(rng, masks)
        td["action"] = torch.as_tensor(actions)
        _, td = ref.step_and_maybe_reset(td)
        venv.step(actions)
