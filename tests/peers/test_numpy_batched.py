"""The peers' numpy view of a TorchRL env agrees with the env step for step; SB3's VecEnv over it."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchrl.envs import TransformedEnv

from components.env.env import CleaningEnv
from components.peers.numpy_batched import NumpyBatchedEnv
from components.transforms.compose import make_transforms
from conftest import draw


def _env(seed: int = 0) -> TransformedEnv:
    return TransformedEnv(CleaningEnv(draw("...", ".#."), 6, seed=seed, max_steps=5, start="random"),
                          make_transforms("all"))


def test_numpy_env__agrees_with_cleaning_env_step_for_step():
    ref, view = _env(), NumpyBatchedEnv(_env())
    td = ref.reset()
    obs = view.reset()
    np.testing.assert_array_equal(obs, td["observation"].numpy())
    rng = np.random.default_rng(0)
    saw_done = 0
    for _ in range(40):
        actions = rng.integers(0, 8, size=6)
        td["action"] = torch.as_tensor(actions)
        stepped, td = ref.step_and_maybe_reset(td)
        out = view.step(actions)
        nxt = stepped["next"]
        np.testing.assert_array_equal(out.rewards, nxt["reward"].reshape(-1).numpy())
        np.testing.assert_array_equal(out.dones, nxt["done"].reshape(-1).numpy())
        np.testing.assert_array_equal(out.terminated, nxt["terminated"].reshape(-1).numpy())
        np.testing.assert_array_equal(out.truncated, nxt["truncated"].reshape(-1).numpy())
        np.testing.assert_array_equal(out.obs, td["observation"].numpy())  # reset rows: the reset obs
        rows = np.flatnonzero(out.dones)
        np.testing.assert_array_equal(out.done_rows, rows)
        np.testing.assert_array_equal(out.terminal_obs, nxt["observation"].numpy()[rows])
        saw_done += len(rows)
    assert saw_done > 0


def test_numpy_env__step_before_reset_and_bad_key_are_clear_errors():
    with pytest.raises(KeyError, match="obs_key"):
        NumpyBatchedEnv(_env(), obs_key="pixels")
    with pytest.raises(RuntimeError, match="reset"):
        NumpyBatchedEnv(_env()).step(np.zeros(6, dtype=np.int64))


def test_sb3_vec_env__auto_reset_infos():
    pytest.importorskip("stable_baselines3")
    from components.peers.sb3_vec_env import CleaningVecEnv

    venv = CleaningVecEnv(NumpyBatchedEnv(_env()))
    assert venv.num_envs == 6 and venv.action_space.n == 8 and venv.observation_space.shape == (18,)
    venv.reset()
    truncated = 0
    for _ in range(12):
        obs, rewards, dones, infos = venv.step(np.zeros(6, dtype=np.int64))
        assert obs.shape == (6, 18) and rewards.dtype == np.float32 and len(infos) == 6
        for i in np.flatnonzero(dones):
            assert infos[i]["terminal_observation"].shape == (18,)
            truncated += infos[i]["TimeLimit.truncated"]
    assert truncated > 0  # heading east forever never cleans the room: the cap cuts it
