"""Bad input to the env raises clear errors naming the allowed values."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from components.env.env import CleaningEnv
from components.env.maps.errors import MapError
from components.env.maps.grid_map import GridMap
from conftest import draw


def test_env__wrong_action_shape_is_refused():
    env = CleaningEnv(draw("...", "..."), 2)
    td = env.reset()
    td["action"] = torch.zeros(2, 8, dtype=torch.int64)
    with pytest.raises(ValueError, match=r"expected shape \(2,\)"):
        env.step(td)


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_env__action_out_of_range_is_refused(backend):
    env = CleaningEnv(draw("...", "..."), 2, backend=backend)
    td = env.reset()
    td["action"] = torch.tensor([0, 8])
    with pytest.raises(ValueError, match="0..7"):
        env.step(td)


def test_env__float_action_is_refused():
    env = CleaningEnv(draw("..."), 1)
    td = env.reset()
    td["action"] = torch.tensor([0.0])
    with pytest.raises(TypeError, match="integer"):
        env._step(td)


@pytest.mark.parametrize("kwargs, match", [
    ({"n_envs": 0}, "n_envs"), ({"max_steps": 0}, "max_steps"),
    ({"start": "corner"}, r"start: expected one of \['fixed', 'random'\]"),
    ({"backend": "cuda"}, "backend"), ({"map_sampling": "x"}, "map_sampling"),
])
def test_env__bad_arguments_name_the_allowed_values(kwargs, match):
    n = kwargs.pop("n_envs", 1)
    with pytest.raises(ValueError, match=match):
        CleaningEnv(draw("..."), n, **kwargs)


def test_map__start_on_obstacle_is_refused():
    with pytest.raises(MapError, match="on an obstacle"):
        draw(".#", start=(0, 1))


def test_map__no_free_tile_is_refused():
    with pytest.raises(MapError, match="at least one free tile"):
        GridMap(np.ones((2, 3), bool), (0, 0))


def test_map__start_outside_is_refused():
    with pytest.raises(MapError, match="outside the 1x3 map"):
        draw("...", start=(1, 0))
