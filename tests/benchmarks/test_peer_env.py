"""``benchmarks/peers/env.py``: the peers' own numba env equals ``CleaningEnv`` under ``variant=all``.

The reference is the env the pipeline builds (``pipeline.build.make_env``: the variant's
transforms over a ``CleaningEnv``), seen through TorchRL's ``step_and_maybe_reset`` with
auto-reset (``components.peers.NumpyBatchedEnv``). Both envs take the same actions, mostly
towards the nearest dirty tile (so episodes both finish and hit the cap), and every step's
observations (before and after the reset), shaped rewards, terminated and truncated flags
must be equal, bit for bit.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from benchmarks.peers.env import DELTAS, PeerCleaningEnv  # noqa: E402
from components.peers.numpy_batched import NumpyBatchedEnv  # noqa: E402
from pipeline.build import make_env  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402

#: The heading of each move (d_row + 1, d_col + 1); the centre (no move) goes east.
_HEADING_OF = np.zeros((3, 3), dtype=np.int64)
for _a, (_dr, _dc) in enumerate(DELTAS):
    _HEADING_OF[_dr + 1, _dc + 1] = _a


def _config(overrides: list[str]):
    with initialize_config_dir(config_dir=str(ROOT / "pipeline" / "conf"), version_base=None):
        return compose("config", overrides=["+experiment=paper_literal", *overrides])


def _actions(obs: np.ndarray, rng: np.random.Generator, greedy: float) -> np.ndarray:
    """Towards DNUT (offset or first step) with probability ``greedy``, else a random heading."""
    toward = _HEADING_OF[np.sign(obs[:, 16]).astype(np.int64) + 1, np.sign(obs[:, 17]).astype(np.int64) + 1]
    random = rng.integers(0, 8, size=obs.shape[0])
    return np.where(rng.random(obs.shape[0]) < greedy, toward, random)


def _compare(overrides: list[str], n_envs: int, steps: int, seed: int, greedy: float = 0.8) -> dict:
    cfg = _config([f"env.n_envs={n_envs}", *overrides])
    settings = load_settings(cfg)
    maps = settings.maps
    ref = NumpyBatchedEnv(make_env(settings, maps, seed=seed))
    r = cfg.env.rewards
    peer = PeerCleaningEnv.from_map(maps[0], n_envs, max_steps=int(cfg.env.max_steps), start_mode=str(cfg.env.start),
                                    rewards=(r.dirty, r.clean, r.obstacle, r.per_turn),
                                    shaping_base=float(cfg.shaping.base), encoding=str(cfg.dnut.encoding),
                                    block_corner_cutting=bool(cfg.env.block_corner_cutting),
                                    streak_source=str(cfg.shaping.get("streak_source", "reward")), seed=seed)
    assert str(cfg.dnut.metric) == "path" and cfg.variant.name == "all"
    obs_ref, obs_peer = ref.reset(), peer.reset().copy()
    assert obs_peer.shape == obs_ref.shape
    mismatches = int((obs_ref != obs_peer).any(-1).sum())
    counts = {"terminated": 0, "truncated": 0}
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        actions = _actions(obs_ref, rng, greedy)
        s = ref.step(actions)
        obs_peer, rew, term, trunc = peer.step(actions)
        bad = (s.obs != obs_peer).any(-1) | (s.rewards != rew) | (s.terminated != term) | (s.truncated != trunc)
        bad[s.done_rows] |= (s.terminal_obs != peer.terminal_obs[s.done_rows]).any(-1)
        mismatches += int(bad.sum())
        counts["terminated"] += int(term.sum())
        counts["truncated"] += int(trunc.sum())
        obs_ref = s.obs
    return {"mismatches": mismatches, **counts}


@pytest.mark.parametrize("overrides", [
    ["env.max_steps=30"],  # empty5x5 from its fixed start, the vs_peers task, episodes cut at 30 steps
    ["env.max_steps=30", "env.start=random"],  # a start tile and heading drawn at every reset
    ["env.max_steps=30", "env.start=random", "dnut.encoding=step"],  # DNUT as the first move of a path
    # RS's streak read from the tile reward (where the config has shaping.streak_source).
    ["env.max_steps=30", "env.start=random", "dnut.encoding=step", "++shaping.streak_source=tile"],
], ids=["fixed-raw", "random-raw", "random-step", "random-step-tile-streak"])
def test_peer_env__equals_cleaning_env_under_variant_all_step_for_step(overrides):
    if any("streak_source" in o for o in overrides) and "streak_source" not in _config([]).variant.transforms[2]:
        pytest.skip("this config's RS has no shaping.streak_source")
    out = _compare(overrides, n_envs=64, steps=2000, seed=3, greedy=0.6)
    assert out["mismatches"] == 0, out
    # Both ways an episode ends happened many times (so auto-resets after either were compared).
    assert out["terminated"] > 200 and out["truncated"] > 200, out


def test_peer_env__equals_cleaning_env_at_the_tasks_own_cap():
    """The task's settings as they are (``max_steps=500``), a random-acting batch: long episodes."""
    out = _compare([], n_envs=64, steps=3000, seed=1, greedy=0.3)
    assert out["mismatches"] == 0, out
    assert out["terminated"] > 100, out


def test_peer_env__refuses_actions_outside_the_headings():
    peer = PeerCleaningEnv(np.ones((3, 3), dtype=bool), (0, 0), 0, 2)
    peer.reset()
    with pytest.raises(ValueError, match="0..7"):
        peer.step(np.array([0, 8]))
