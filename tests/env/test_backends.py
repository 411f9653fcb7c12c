"""The numba (CPU) and torch backends give identical trajectories, resets included."""

from __future__ import annotations

import numpy as np
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap
from test_env_properties import maps


def trajectory(backend: str, gmaps: list[GridMap], actions: torch.Tensor, **kw):
    env = CleaningEnv(gmaps, actions.shape[1], backend=backend, seed=11, **kw)
    td = env.reset()
    out = []
    for a in actions:
        td["action"] = a
        step, td = env.step_and_maybe_reset(td)
        out.append(step.exclude("action"))
    return torch.stack(out)


@settings(max_examples=40, deadline=None)
@given(a=maps(), b=maps(), seed=st.integers(0, 1000), start=st.sampled_from(["fixed", "random"]),
       corner=st.booleans())
def test_backends__identical_trajectories(a, b, seed, start, corner):
    actions = torch.from_numpy(np.random.default_rng(seed).integers(0, 8, size=(60, 5)))
    kw = dict(max_steps=25, start=start, block_corner_cutting=corner, map_sampling="random")
    x = trajectory("numba", [a, b], actions, **kw)
    y = trajectory("torch", [a, b], actions, **kw)
    assert set(x.keys(True, True)) == set(y.keys(True, True))
    for key in x.keys(True, True):
        assert torch.equal(x[key], y[key]), key


@settings(max_examples=40, deadline=None)
@given(a=maps(), b=maps(), seed=st.integers(0, 1000), corner=st.booleans(), radius=st.integers(1, 5),
       metric=st.sampled_from(["lidar", "euclidean", "chebyshev"]))
def test_backends__identical_known_maps_with_the_sensor(a, b, seed, corner, radius, metric):
    actions = torch.from_numpy(np.random.default_rng(seed).integers(0, 8, size=(60, 5)))
    kw = dict(max_steps=25, start="random", block_corner_cutting=corner, map_sampling="random",
              sensor_radius=radius, sensor_metric=metric)
    x = trajectory("numba", [a, b], actions, **kw)
    y = trajectory("torch", [a, b], actions, **kw)
    assert {"known", "known_done"} <= set(x["next"].keys())
    assert set(x.keys(True, True)) == set(y.keys(True, True))
    for key in x.keys(True, True):
        assert torch.equal(x[key], y[key]), key
