"""Calls out of order get a clear error instead of plausible garbage."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from components.env.env import CleaningEnv
from conftest import draw


def _action(env: CleaningEnv) -> TensorDict:
    return TensorDict({"action": torch.zeros(env.n_envs, dtype=torch.int64)}, batch_size=[env.n_envs])


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_env__step_before_reset_is_refused(backend):
    env = CleaningEnv(draw("...", "..."), 2, seed=0, backend=backend)
    with pytest.raises(RuntimeError, match=r"expected reset\(\) before step\(\).*2 of 2 rows never reset"):
        env.step(_action(env))
    env.reset()
    out = env.step(_action(env))["next"]
    assert not out["done"].any() and out["dirty_left"].tolist() == [[4], [4]]


def test_env__a_partial_first_reset_leaves_the_other_rows_refused():
    env = CleaningEnv(draw("...", "..."), 3, seed=0)
    env.reset(TensorDict({"_reset": torch.tensor([[True], [False], [True]])}, batch_size=[3]))
    with pytest.raises(RuntimeError, match=r"1 of 3 rows never reset \(rows 1\)"):
        env.step(_action(env))


@pytest.mark.parametrize("steps", [0, -3, 2.5, True])
def test_env__rollout_without_steps_is_refused_clearly(steps):
    env = CleaningEnv(draw("..."), 1, seed=0)
    with pytest.raises(ValueError, match=r"rollout: expected max_steps a positive integer"):
        env.rollout(steps)
    assert env.rollout(2).shape == (1, 2)
