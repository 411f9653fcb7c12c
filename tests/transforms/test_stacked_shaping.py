"""RS: the paper's worked examples, per-env streaks, partial resets, finite rewards."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest
import torch
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from components.transforms.stacked_shaping import StackedValueShaping, auto_cap, power_table


def _env(drawn_map, rows, n=1, transform=None, **kw) -> TransformedEnv:
    maps = [drawn_map(*r) for r in rows] if isinstance(rows[0], tuple) else drawn_map(*rows)
    return TransformedEnv(CleaningEnv(maps, n, **kw), transform or StackedValueShaping(1.5))


def _step(env, td, actions):
    td["action"] = torch.tensor(actions, dtype=torch.int64)
    return env.step_and_maybe_reset(td)


def test_stacked_shaping__three_positive_rewards_total_10_125(drawn_map):
    env = _env(drawn_map, ("....",), reward_dirty=1.0, reward_per_turn=0.0)
    td = env.reset()
    rewards = []
    for _ in range(3):
        out, td = _step(env, td, [0])
        rewards.append(out["next", "reward"].item())
        assert out["next", "env_reward"].item() == 1.0
    assert rewards == [2.5, 3.25, 4.375]
    assert sum(rewards) == 10.125


def test_stacked_shaping__three_negative_rewards_total_0(drawn_map):
    env = _env(drawn_map, ("....",), reward_obstacle=-1.0, reward_per_turn=0.0)
    td = env.reset()
    rewards = [_step(env, td, [2])[0]["next", "reward"].item() for _ in range(3)]  # north: the wall
    assert rewards == [0.0, 0.0, 0.0]


def test_stacked_shaping__shape_reward_reproduces_paper_examples_directly():
    rs = StackedValueShaping(1.5)
    plus = [rs.shape_reward(torch.ones(1, 1), torch.ones(1, 1)).item() for _ in range(3)]
    assert sum(plus) == 10.125
    rs = StackedValueShaping(1.5)
    minus = [rs.shape_reward(-torch.ones(1, 1), -torch.ones(1, 1)).item() for _ in range(3)]
    assert sum(minus) == 0.0


def test_stacked_shaping__default_rewards_turn_breaks_streak_unless_tile_source(drawn_map):
    # East into dirty (0, no turn) twice, then south-east into dirty (0 tile, -0.5 turn).
    rows = ("....", "....")
    for source, expected_k in (("reward", [1, 2, 0]), ("tile", [1, 2, 3])):
        env = _env(drawn_map, rows, transform=StackedValueShaping(1.5, streak_source=source))
        td = env.reset()
        ks, shaped = [], []
        for a in (0, 0, 7):
            out, td = _step(env, td, [a])
            ks.append(out["next", "stacked_value"].item())
            shaped.append(out["next", "reward"].item() - out["next", "env_reward"].item())
        assert ks == expected_k
        assert shaped == pytest.approx([1.5 ** k for k in expected_k])


def test_stacked_shaping__streak_resets_in_one_env_without_touching_others(drawn_map):
    # Row 0 holds a 1x2 room (done after one east move), row 1 a 1x5 room.
    env = _env(drawn_map, [("..",), (".....",)], n=2)
    td = env.reset()
    out, td = _step(env, td, [0, 0])
    assert out["next", "done"].squeeze(-1).tolist() == [True, False]
    assert env.transform.k.squeeze(-1).tolist() == [0, 1]  # row 0 was reset, row 1 kept its streak
    assert td["stacked_value"].squeeze(-1).tolist() == [0, 1]
    out, td = _step(env, td, [0, 0])
    assert out["next", "stacked_value"].squeeze(-1).tolist() == [1, 2]
    assert out["next", "reward"].squeeze(-1).tolist() == [1.5, 2.25]


def test_stacked_shaping__full_reset_clears_every_streak(drawn_map):
    env = _env(drawn_map, (".....",), n=3)
    td = env.reset()
    _step(env, td, [0, 0, 0])
    env.reset()
    assert env.transform.k.abs().sum().item() == 0


def test_stacked_shaping__long_streak_never_non_finite():
    rs = StackedValueShaping(1.5)
    assert rs.k_cap == auto_cap(1.5) == 201
    ones = torch.zeros(4, 1)
    for _ in range(300):
        shaped = rs.shape_reward(ones, ones)
    assert torch.isfinite(shaped).all()
    assert rs.k.max().item() == 201
    huge = StackedValueShaping(1e30)
    for _ in range(5):
        shaped = huge.shape_reward(torch.full((2, 1), 3e38), ones[:2])
    assert torch.isfinite(shaped).all()


@pytest.mark.parametrize("base, max_streak", [(1.5, None), (1.5, 7), (1e30, None)])
def test_stacked_shaping__numba_step_equals_the_torch_formula_bit_for_bit(base, max_streak):
    """The CPU kernel (issue 19) against the float64 formula it replaced, caps and clamps included."""
    rs = StackedValueShaping(base, max_streak=max_streak)
    gen = torch.Generator().manual_seed(0)
    k = torch.zeros(64, 1, dtype=torch.int64)
    table = torch.pow(base, torch.arange(rs.k_cap + 1, dtype=torch.float64))
    for _ in range(40):
        reward = torch.tensor([-2.0, -1.5, -1.0, -0.5, 0.0, 0.25, 3e38, -3e38])[torch.randint(8, (64, 1), generator=gen)]
        streak = torch.where(torch.rand(64, 1, generator=gen) < 0.8, reward.abs(), reward)
        k = ((k + 1) * (streak >= 0)).clamp(max=rs.k_cap)
        expected = (reward.double() + table[k]).clamp(-3.4028234663852886e38, 3.4028234663852886e38).float()
        shaped = rs.shape_reward(reward, streak)
        assert torch.equal(rs.k, k) and torch.equal(shaped, expected)


@pytest.mark.parametrize("base", [1.5, 1.37, 1.01, 2.5])
def test_stacked_shaping__power_table_is_correctly_rounded(base):
    # Exact rationals: the table must not depend on a CPU's pow kernel (torch.pow's float64
    # bits differ between instruction sets).
    cap = auto_cap(base)
    # Every power up to 300, then 200 spread to the cap, and the cap: the exact rationals of
    # base=1.01's 8,222 powers take a minute, and rounding drift would show on the way up anyway.
    ks = sorted({*range(min(cap, 300) + 1), *range(300, cap + 1, max(1, (cap - 300) // 200)), cap})
    table = power_table(base, cap).tolist()
    assert len(table) == cap + 1
    assert [table[k] for k in ks] == [float(Fraction(base) ** k) for k in ks]


def test_stacked_shaping__max_streak_caps_k():
    rs = StackedValueShaping(2.0, max_streak=2)
    bonus = [rs.shape_reward(torch.zeros(1, 1), torch.zeros(1, 1)).item() for _ in range(4)]
    assert bonus == [2.0, 4.0, 4.0, 4.0]


def test_stacked_shaping__base_at_most_one_needs_no_cap():
    assert auto_cap(1.0) is None and auto_cap(0.5) is None
    rs = StackedValueShaping(0.5)
    assert [rs.shape_reward(torch.zeros(1, 1), torch.zeros(1, 1)).item() for _ in range(2)] == [0.5, 0.25]


@pytest.mark.parametrize("kwargs, error", [
    ({"base": 0.0}, ValueError), ({"base": math.inf}, ValueError), ({"base": "1.5"}, ValueError),
    ({"streak_source": "turn"}, ValueError), ({"max_streak": -1}, ValueError),
])
def test_stacked_shaping__bad_arguments_raise(kwargs, error):
    with pytest.raises(error, match="expected"):
        StackedValueShaping(**kwargs)


def test_stacked_shaping__a_base_whose_first_bonus_overflows_is_refused():
    # 1e308 used to give a streak cap of 0: a constant +1 bonus, silently.
    with pytest.raises(ValueError, match=r"base: expected at most 3.4e\+35 .*got 1e\+308"):
        StackedValueShaping(1e308)
    near = StackedValueShaping(1e35)
    assert near.k_cap == 1
    with pytest.raises(ValueError, match=r"base: expected a positive number .*got nan"):
        StackedValueShaping(math.nan)


@pytest.mark.parametrize("n", [1, 64])
def test_stacked_shaping__specs_pass_check_env_specs(drawn_map, n):
    env = _env(drawn_map, ("....", "..#."), n=n)
    check_env_specs(env)
