"""The fast greedy check gives exactly today's ``greedy_episodes`` result, check after check.

Two identical eval envs (same maps, rows, seed): one is checked by ``greedy_episodes``
(TorchRL's rollout), the other by ``GreedyCheck``; the results must be equal (``==``, not
close) for several checks in a row (the starts are drawn from each env's generator, so the
generators must stay in step too), on empty5x5 from its fixed start, a bank of furnished
5x5 rooms from random starts (32 rows, as the recipe's eval env), a non-square hand-drawn
room, for the paper's variants (ALL with DNUT step and raw, no_rs, no_es, no_dnut,
original) and the learned cleaner's stack, PPO and DQN policies, randomly initialised and
briefly trained, with checks capped before the rooms are clean.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict.nn import TensorDictModule
from torchrl.envs import ActionMask, TransformedEnv

from components.env.constants import DELTAS
from components.env.env import CleaningEnv
from components.env.maps.generator import RoomGenerator
from components.env.maps.loader import load_map
from components.training.dqn import DQNConfig, DQNTrainer
from components.training.greedy.fast import GreedyCheck, greedy_check
from components.training.greedy.reference import greedy_episodes
from components.training.loop import LoopConfig, train_loop
from components.training.move_scorer import ScorerNetworks
from components.training.ppo import PPOConfig, PPOTrainer
from components.transforms.compose import make_transforms, variant_transforms
from components.transforms.coarse_maps import CoarseMaps
from components.transforms.dirt_distance import DirtDistance
from components.transforms.distance_cost import DistanceCost
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask
from conftest import draw


def _maps(name: str) -> tuple[list, int, str]:
    """Maps, rows and start mode of a case's eval env."""
    if name == "empty5x5":
        return [load_map("empty5x5")], 1, "fixed"
    if name == "bank":  # the recipe's furnished 5x5 rooms, random starts, 32 rows
        gen = RoomGenerator(height=[5, 5], width=[5, 5], furniture_density=0.15, furniture_size=1)
        return [gen(np.random.default_rng(s)) for s in range(16)], 32, "random"
    if name == "drawn":  # non-square, furniture, a diagonal gap
        return [draw("...#...", ".#...#.", "...#..#", "#......")], 8, "random"
    if name == "tiny":  # small enough that a random policy cleans some rows
        return [draw("..#", "...")], 16, "random"
    raise ValueError(name)


def _transforms(variant: str, encoding: str, backend: str) -> list:
    if variant == "cleaner":
        return [LocalTileRewards(7), DirtDistance(), CoarseMaps([3, 9], window=5), MoveMask(), ActionMask(),
                DistanceCost(0.2)]
    return variant_transforms(variant, dnut_encoding=encoding, backend=backend)


def _env(case: dict, seed: int = 7) -> TransformedEnv:
    maps, rows, start = _maps(case["map"])
    base = CleaningEnv(maps, rows, start=start, map_sampling="random" if len(maps) > 1 else "cycle", seed=seed,
                       max_steps=case.get("env_cap", 500), backend=case.get("backend", "auto"))
    return TransformedEnv(base, make_transforms(_transforms(case["variant"], case.get("encoding", "step"),
                                                            case.get("backend", "auto"))))


def _trainer(case: dict, env: TransformedEnv):
    obs_dim = int(env.observation_spec["observation"].shape[-1])
    torch.manual_seed(0)
    if case.get("algo") == "dqn":
        return DQNTrainer(obs_dim, env.action_spec, DQNConfig(frames_per_batch=512, warmup_frames=512,
                                                              batch_size=256, updates_per_batch=4, dueling=True))
    networks = ScorerNetworks(window=7, hidden=[16], context=8, turn_penalty=0.5) if case["variant"] == "cleaner" \
        else None
    return PPOTrainer(obs_dim, env.action_spec, PPOConfig(frames_per_batch=1024, minibatch_size=512,
                                                          networks=networks))


def _briefly_train(case: dict, trainer) -> None:
    """A few updates on the case's maps and stack (64 rows, random starts): weights that are not the initial ones."""
    maps = _maps(case["map"])[0]
    env = TransformedEnv(CleaningEnv(maps, 64, start="random", map_sampling="random" if len(maps) > 1 else "cycle",
                                     seed=3),
                         make_transforms(_transforms(case["variant"], case.get("encoding", "step"), "auto")))
    train_loop(env, trainer, LoopConfig(frames=3 * trainer.frames_per_batch, progress=False))


CASES = [
    {"map": "empty5x5", "variant": "all", "encoding": "raw"},
    {"map": "empty5x5", "variant": "all", "encoding": "step", "trained": True},
    {"map": "bank", "variant": "all", "encoding": "step"},
    {"map": "bank", "variant": "all", "encoding": "step", "trained": True},
    {"map": "bank", "variant": "all", "encoding": "raw", "trained": True},
    {"map": "bank", "variant": "no_rs", "encoding": "step", "trained": True},
    {"map": "bank", "variant": "no_es", "encoding": "raw"},
    {"map": "drawn", "variant": "all", "encoding": "step", "trained": True},
    {"map": "drawn", "variant": "no_es", "encoding": "step"},
    {"map": "drawn", "variant": "no_dnut"},
    {"map": "drawn", "variant": "original"},
    {"map": "drawn", "variant": "all", "encoding": "bounded", "backend": "torch"},
    {"map": "tiny", "variant": "all", "encoding": "step", "env_cap": 12},
    {"map": "bank", "variant": "all", "encoding": "step", "algo": "dqn", "trained": True},
    {"map": "drawn", "variant": "cleaner", "trained": True},
]


def _name(case: dict) -> str:
    return "-".join(str(v) if not isinstance(v, bool) else k for k, v in case.items())


@pytest.mark.parametrize("case", CASES, ids=_name)
def test_fast_check__equals_greedy_episodes_check_after_check(case):
    old_env, new_env = _env(case), _env(case)
    trainer = _trainer(case, old_env)
    if case.get("trained"):
        _briefly_train(case, trainer)
    check = GreedyCheck(new_env, trainer.policy)
    assert check.fast
    caps = [3, 40, 40, 150] if case["map"] != "empty5x5" else [3, 27, 27, 150]
    for cap in caps:  # a capped check first: no row can clean the room in 3 steps
        old = greedy_episodes(old_env, trainer.policy, cap)
        new = check(cap)
        assert new == old, f"cap {cap}"
        if cap == 3:
            assert new["cleaned_all"] == 0.0 and new["steps"] == 3.0
    assert torch.equal(old_env.base_env._rng.get_state(), new_env.base_env._rng.get_state())
    for key in ("_grid", "_pos", "_heading", "_steps", "_dirty", "_map_id"):  # the base env as the rollout leaves it
        assert torch.equal(getattr(old_env.base_env, key), getattr(new_env.base_env, key)), key


def _dnut_follower(env: TransformedEnv) -> PPOTrainer:
    """A linear PPO actor that moves along DNUT's first step and prefers dirty tiles: it cleans rooms."""
    trainer = PPOTrainer(19, env.action_spec, PPOConfig(hidden=()))
    linear = trainer.actor.module[0].module[0]
    with torch.no_grad():
        linear.weight.zero_()
        linear.bias.zero_()
        for a, (dr, dc) in enumerate(DELTAS):
            linear.weight[a, a] = 1.0  # its tile reward: dirty 0 beats clean -1 and walls -2
            linear.weight[a, 16], linear.weight[a, 17] = 2.0 * dr, 2.0 * dc
    return trainer


def test_fast_check__some_rows_clean_some_are_cut_by_the_env_cap():
    case = {"map": "drawn", "variant": "all", "encoding": "step", "env_cap": 22}
    old_env, new_env = _env(case), _env(case)
    trainer = _dnut_follower(old_env)
    results = [(greedy_episodes(old_env, trainer.policy, 40), greedy_check(new_env, trainer.policy, 40))
               for _ in range(4)]
    assert all(new == old for old, new in results)
    assert any(0.0 < old["cleaned_all"] < 1.0 for old, _ in results), results
    solved = (greedy_episodes(old_env, trainer.policy, 500), GreedyCheck(new_env, trainer.policy)(500))
    assert solved[0] == solved[1]


def test_fast_check__elite_set_cap_truncates_as_in_the_rollout():
    maps, rows, start = _maps("bank")
    envs = [TransformedEnv(CleaningEnv(maps, rows, start=start, map_sampling="random", seed=5),
                           make_transforms("all", dnut_encoding="step", max_steps=9)) for _ in range(2)]
    trainer = _trainer({"variant": "all"}, envs[0])
    for cap in (5, 30):
        assert GreedyCheck(envs[1], trainer.policy)(cap) == greedy_episodes(envs[0], trainer.policy, cap)


def test_fast_check__falls_back_to_the_rollout_for_a_policy_of_another_form():
    case = {"map": "drawn", "variant": "all", "encoding": "step"}
    old_env, new_env = _env(case), _env(case)
    trainer = _trainer(case, old_env)
    argmax = TensorDictModule(lambda obs: trainer.policy.module[0].module(obs).argmax(-1), in_keys=["observation"],
                              out_keys=["action"])
    check = GreedyCheck(new_env, argmax)
    assert not check.fast
    assert check(40) == greedy_episodes(old_env, argmax, 40)


def test_fast_check__rejects_a_cap_that_is_not_a_positive_integer():
    env = _env({"map": "empty5x5", "variant": "all"})
    with pytest.raises(ValueError, match="max_steps"):
        GreedyCheck(env, _trainer({"variant": "all"}, env).policy)(0)


@pytest.mark.parametrize("given_keys", [False, True])
def test_fast_check__an_env_with_a_range_sensor_takes_the_rollout(given_keys):
    """The fast path steps the grid alone: with a sensor (known map) it must not apply, even
    for a stack whose inputs were told to read the full grid."""
    maps, rows, start = _maps("drawn")
    keys = {"in_keys": ["grid", "position", "heading"]} if given_keys else {}
    envs = [TransformedEnv(CleaningEnv(maps, rows, start=start, seed=5, sensor_radius=2),
                           make_transforms([LocalTileRewards(**keys)])) for _ in range(2)]
    trainer = _trainer({"variant": "no_dnut"}, envs[0])
    check = GreedyCheck(envs[1], trainer.policy)
    assert not check.fast
    assert check(30) == greedy_episodes(envs[0], trainer.policy, 30)
