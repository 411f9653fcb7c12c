"""``sensor_radius=None`` (``env.sensor.radius=full``, the default) is the env as it was before the
range sensor existed, bit for bit, on every built-in room.

A fixed action schedule is replayed on each room (8 rows, random starts, a 120-step cap so
rows truncate and reset), under both diagonal rules and on both backends, and every key of
every step's ``"next"`` tensordict is hashed. The digests were recorded on commit 331835e,
before the sensor code path existed; env transitions for given actions are exact on every
machine (integer state, a reward table of constants), so they may be pinned.
"""

from __future__ import annotations

import hashlib

import components  # noqa: F401  (before torch: the OpenMP wait policy)
import pytest
import torch

from components.env.env import CleaningEnv
from components.env.maps.rooms import BUILTIN_ROOMS, load_room

#: room -> (digest with corner cutting allowed, digest with it blocked), recorded on 331835e (both backends alike).
RECORDED = {
    "apartment24x32": ("1558a3a74ab833c4", "fb5914feacdd0d43"),
    "bedroom10x14": ("64ddec31183b38f4", "9504564dd760d3f2"),
    "corridor4x30": ("e89d04b0c2a96da3", "86a021794e57d7e1"),
    "empty5x5": ("d5b037fa1f4fb1fb", "d5b037fa1f4fb1fb"),
    "kitchen12x8": ("4bea17343d2b6b47", "6192423fa86f43d3"),
    "living20": ("003c1ea7394b9ae8", "cc85eadb69df775e"),
    "lshaped14x18": ("a1901f29eaf870e8", "3d6f65fff7d4d709"),
    "office16x24": ("95af8fac24c4ff84", "4cdfd8f5602d6c8d"),
}


def replay_digest(name: str, backend: str, block_corner_cutting: bool) -> str:
    env = CleaningEnv(load_room(name), 8, max_steps=120, start="random", block_corner_cutting=block_corner_cutting,
                      backend=backend, seed=3)
    td = env.reset()
    digest = hashlib.sha256()
    rows = torch.arange(8)
    for t in range(300):
        td["action"] = (t * 3 + rows * 5 + (t * rows) % 7) % 8
        out, td = env.step_and_maybe_reset(td)
        nxt = out.get("next")
        for key in sorted(nxt.keys()):
            value = nxt.get(key)
            value = value + 0.0 if value.dtype.is_floating_point else value  # -0.0 and 0.0 are one value
            digest.update(key.encode())
            digest.update(value.contiguous().numpy().tobytes())
    return digest.hexdigest()[:16]


def test_sensor_off__every_builtin_room_is_recorded():
    assert set(RECORDED) == set(BUILTIN_ROOMS)


@pytest.mark.parametrize("name", sorted(BUILTIN_ROOMS))
@pytest.mark.parametrize("backend", ["numba", "torch"])
@pytest.mark.parametrize("blocked", [False, True], ids=["corners-cut", "corners-blocked"])
def test_sensor_off__replay_equals_the_env_before_the_sensor(name, backend, blocked):
    assert replay_digest(name, backend, blocked) == RECORDED[name][int(blocked)]
