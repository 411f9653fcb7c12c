"""TorchRL's own spec check on the env, batched and on non-square, multi-map banks."""

from __future__ import annotations

import pytest
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from conftest import draw


@pytest.mark.parametrize("n_envs", [1, 64])
@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_env__check_env_specs_passes(n_envs, backend):
    env = CleaningEnv(draw("....#", ".#...", "....."), n_envs, backend=backend, max_steps=7, seed=0)
    check_env_specs(env, seed=0)


def test_env__check_env_specs_on_a_mixed_bank_with_random_starts():
    env = CleaningEnv([draw("...", "..."), draw("....", "#..."), draw(".")], 64,
                      start="random", map_sampling="random", max_steps=5, seed=0)
    check_env_specs(env, seed=0)
    assert env.grid_shape == (2, 4)
