"""Hand-worked step scenarios on small non-square maps (SPEC sections 1-3)."""

from __future__ import annotations

import math

import pytest
import torch

from components.env.constants import CLEAN, DIRTY, OBSTACLE
from components.env.env import CleaningEnv
from conftest import draw

DIAG = 0.5 * math.sqrt(2.0)


def step(env: CleaningEnv, td, *actions: int):
    td["action"] = torch.tensor(actions, dtype=torch.int64)
    out = env.step(td)
    return out["next"]


def scalar(td, key: str, row: int = 0):
    return td[key][row].item() if td[key][row].numel() == 1 else td[key][row].tolist()


@pytest.fixture(params=["numba", "torch"])
def backend(request) -> str:
    return request.param


def make(gmap, backend: str = "numba", n: int = 1, **kw) -> CleaningEnv:
    return CleaningEnv(gmap, n, backend=backend, seed=0, **kw)


def test_env__reset_state_start_clean_and_east(backend):
    env = make(draw("....", ".#..", "...."), backend)
    td = env.reset()
    assert td["position"][0].tolist() == [0, 0]
    assert td["heading"][0].item() == 0
    assert td["grid"][0, 0, 0].item() == CLEAN
    assert td["grid"][0, 1, 1].item() == OBSTACLE
    assert td["grid"][0, 2, 3].item() == DIRTY
    assert td["dirty_left"][0].item() == 10  # 11 free tiles, start already clean
    assert not td["done"].any()


def test_env__straight_move_east_into_dirty(backend):
    env = make(draw("....", ".#..", "...."), backend)
    nxt = step(env, env.reset(), 0)
    assert nxt["position"][0].tolist() == [0, 1]
    assert scalar(nxt, "reward") == 0.0
    assert scalar(nxt, "tile_reward") == 0.0
    assert scalar(nxt, "distance") == pytest.approx(0.5)
    assert scalar(nxt, "turns") == 0
    assert scalar(nxt, "new_tile") is True
    assert scalar(nxt, "collision") is False
    assert scalar(nxt, "dirty_left") == 9
    assert nxt["grid"][0, 0, 1].item() == CLEAN


def test_env__south_on_non_square_map_changes_row_not_col(backend):
    env = make(draw(".....", "....."), backend, )
    td = env.reset()
    for _ in range(4):
        td = step(env, td, 0)
    nxt = step(env, td, 6)
    assert nxt["position"][0].tolist() == [1, 4]
    assert scalar(nxt, "turns") == 2
    assert scalar(nxt, "reward") == -1.0  # dirty 0 + two 45-degree units


def test_env__diagonal_move_costs_one_turn_and_sqrt2_distance(backend):
    env = make(draw("....", ".#..", "...."), backend)
    td = step(env, env.reset(), 0)  # (0, 1)
    nxt = step(env, td, 7)  # SE to (1, 2)
    assert nxt["position"][0].tolist() == [1, 2]
    assert scalar(nxt, "distance") == pytest.approx(DIAG)
    assert scalar(nxt, "turns") == 1
    assert scalar(nxt, "reward") == -0.5


def test_env__diagonal_into_obstacle_is_blocked(backend):
    env = make(draw("....", ".#..", "...."), backend)
    nxt = step(env, env.reset(), 7)  # SE to (1, 1) = obstacle
    assert nxt["position"][0].tolist() == [0, 0]
    assert nxt["heading"][0].item() == 7
    assert scalar(nxt, "collision") is True
    assert scalar(nxt, "distance") == 0.0
    assert scalar(nxt, "reward") == -2.5


def test_env__corner_cutting_allowed_by_default(backend):
    env = make(draw(".#..", "...."), backend)
    nxt = step(env, env.reset(), 7)
    assert nxt["position"][0].tolist() == [1, 1]


def test_env__blocked_diagonal_keeps_position_without_corner_cutting(backend):
    env = make(draw(".#..", "...."), backend, block_corner_cutting=True)
    nxt = step(env, env.reset(), 7)
    assert nxt["position"][0].tolist() == [0, 0]
    assert nxt["heading"][0].item() == 7
    assert scalar(nxt, "collision") is True
    assert scalar(nxt, "reward") == -2.5


def test_env__wall_bump_stays_turns_and_costs_two(backend):
    env = make(draw("...", "..."), backend)
    nxt = step(env, env.reset(), 2)  # north out of the map
    assert nxt["position"][0].tolist() == [0, 0]
    assert nxt["heading"][0].item() == 2
    assert scalar(nxt, "collision") is True
    assert scalar(nxt, "tile_reward") == -2.0
    assert scalar(nxt, "reward") == -3.0
    assert scalar(nxt, "new_tile") is False


@pytest.mark.parametrize("heading", range(8))
@pytest.mark.parametrize("action", range(8))
def test_env__every_turn_amount_both_ways(backend, heading, action):
    gmap = draw("...", "...", "...", "...", start=(1, 1), heading=heading)
    env = make(gmap, backend)
    nxt = step(env, env.reset(), action)
    expected = {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 3, 6: 2, 7: 1}[(action - heading) % 8]
    assert scalar(nxt, "turns") == expected
    assert scalar(nxt, "reward") == pytest.approx(-0.5 * expected)


def test_env__revisit_reads_minus_one_and_is_not_new(backend):
    env = make(draw("...", "..."), backend)
    td = step(env, env.reset(), 0)
    td = step(env, td, 4)  # back west: turns 4 (-2) + clean (-1)
    assert td["position"][0].tolist() == [0, 0]
    assert scalar(td, "reward") == -3.0
    assert scalar(td, "new_tile") is False
    assert scalar(td, "collision") is False
    assert scalar(td, "dirty_left") == 4


def test_env__terminates_when_last_dirty_tile_cleaned(backend):
    env = make(draw("..."), backend)
    td = step(env, env.reset(), 0)
    assert not td["done"].any()
    td = step(env, td, 0)
    assert scalar(td, "terminated") is True
    assert scalar(td, "truncated") is False
    assert scalar(td, "done") is True
    assert scalar(td, "dirty_left") == 0


def test_env__truncates_at_max_steps(backend):
    env = make(draw("....", "...."), backend, max_steps=2)
    td = step(env, env.reset(), 0)
    assert not td["truncated"].any()
    td = step(env, td, 4)
    assert scalar(td, "truncated") is True
    assert scalar(td, "terminated") is False
    assert scalar(td, "done") is True
    assert scalar(td, "step_count") == 2


def test_env__unreachable_tiles_are_walls_and_do_not_block_termination(backend):
    gmap = draw("..#.", "..#.")  # right column cannot be reached
    env = make(gmap, backend)
    td = env.reset()
    assert td["grid"][0, 0, 3].item() == OBSTACLE
    assert td["dirty_left"][0].item() == 3
    for a in (0, 6, 4):
        td = step(env, td, a)
    assert scalar(td, "terminated") is True


def test_env__partial_reset_only_touches_masked_rows(backend):
    env = make(draw("...", "..."), backend, n=2)
    td = step(env, env.reset(), 0, 6)
    td["_reset"] = torch.tensor([[True], [False]])
    reset = env.reset(td)
    assert reset["position"].tolist() == [[0, 0], [1, 0]]
    assert reset["step_count"].tolist() == [[0], [1]]
    assert reset["grid"][1, 1, 0].item() == CLEAN
    assert reset["grid"][0, 0, 1].item() == DIRTY


def test_env__step_and_maybe_reset_resets_only_finished_rows(backend):
    env = make(draw("..", ".."), backend, n=2)
    td = env.reset()
    for actions in ((0, 6), (6, 0), (4, 4)):  # row 0 cleans all; row 1 ends on a revisit
        td["action"] = torch.tensor(actions)
        out, td = env.step_and_maybe_reset(td)
    assert out["next", "done"].squeeze(-1).tolist() == [True, False]
    assert td["position"].tolist() == [[0, 0], [1, 0]]
    assert td["step_count"].squeeze(-1).tolist() == [0, 3]
    assert (out["next", "grid"][0] == CLEAN).all()  # the terminal state survives the reset
    assert td["grid"][0].tolist() == [[CLEAN, DIRTY], [DIRTY, DIRTY]]


def test_env__rows_hold_maps_of_different_sizes(backend):
    small, wide = draw("..", ".."), draw(".....")
    env = make([small, wide], backend, n=2)
    td = env.reset()
    assert env.grid_shape == (2, 5)
    assert td["grid"][0, 0, 2].item() == OBSTACLE  # padding of the 2x2 map
    assert td["dirty_left"].squeeze(-1).tolist() == [3, 4]
    td = step(env, td, 0, 0)
    td = step(env, td, 0, 0)
    assert td["position"].tolist() == [[0, 1], [0, 2]]
    assert scalar(td, "collision", 0) is True


def test_env__random_start_same_seed_same_starts(backend):
    gmap = draw("......", "..##..", "......")
    a = CleaningEnv(gmap, 16, start="random", seed=7, backend=backend).reset()
    b = CleaningEnv(gmap, 16, start="random", seed=7, backend=backend).reset()
    c = CleaningEnv(gmap, 16, start="random", seed=8, backend=backend).reset()
    assert torch.equal(a["position"], b["position"]) and torch.equal(a["heading"], b["heading"])
    assert not torch.equal(a["position"], c["position"])
    obstacles = torch.tensor(gmap.obstacles)
    assert not obstacles[a["position"][:, 0], a["position"][:, 1]].any()


def test_env__set_seed_replays_the_same_random_starts(backend):
    env = CleaningEnv(draw("....", "...."), 8, start="random", backend=backend)
    env.set_seed(3)
    first = env.reset()["position"].clone()
    env.set_seed(3)
    assert torch.equal(env.reset()["position"], first)


def test_env__unseeded_env_leaves_the_global_torch_generator_alone():
    torch.manual_seed(5)
    expected = torch.rand(3)
    torch.manual_seed(5)
    CleaningEnv(draw("..."), 2, start="random").reset()
    assert torch.equal(torch.rand(3), expected)
