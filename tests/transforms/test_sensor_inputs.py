"""The paper's inputs on the known map of a range sensor: exact scenarios, keys and specs."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import ActionMask, TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.constants import UNKNOWN
from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.transforms.coarse_maps import CoarseMaps
from components.transforms.compose import make_transforms
from components.transforms.dirt_distance import DirtDistance
from components.transforms.distance_cost import DistanceCost
from components.transforms.full_grid import FullGridObservation
from components.transforms.local_view import LocalTileRewards
from components.transforms.move_mask import MoveMask
from components.transforms.nearest_dirty import NearestDirty
from components.transforms.time_cost import TimeCost
from conftest import draw

U = UNKNOWN
MAP_TRANSFORMS = (LocalTileRewards, NearestDirty, FullGridObservation, DirtDistance, CoarseMaps, MoveMask)


def cleaner_stack() -> list:
    """``variant=cleaner``'s transforms, as ``pipeline/conf/variant/cleaner.yaml`` lists them."""
    return [LocalTileRewards(window=7), DirtDistance(), CoarseMaps(scales=[3, 9], window=5), MoveMask(),
            ActionMask(), DistanceCost(weight=0.2), TimeCost(weight=0.0)]


def known(*rows: list[int]) -> torch.Tensor:
    return torch.tensor([rows], dtype=torch.int8)


@pytest.mark.parametrize("cls", MAP_TRANSFORMS)
@pytest.mark.parametrize("radius, key", [(None, "grid"), (2, "known")])
def test_inputs__map_key_follows_the_env(cls, radius, key):
    env = TransformedEnv(CleaningEnv(draw("....", "...."), 2, sensor_radius=radius), cls())
    assert env.transform.in_keys[0] == key
    check_env_specs(env, seed=0)


def test_inputs__given_in_keys_are_kept_with_a_sensor():
    t = NearestDirty(in_keys=["grid", "position", "map_id"])
    env = TransformedEnv(CleaningEnv(draw("...."), 1, sensor_radius=1), t)  # noqa: F841 (t holds it weakly)
    assert t.in_keys[0] == "grid" and t.path_tables() is not None


def test_inputs__variant_stacks_read_the_known_map_unchanged():
    for transforms in (make_transforms("all", dnut_encoding="step"), make_transforms(cleaner_stack())):
        env = TransformedEnv(CleaningEnv(load_room("kitchen12x8"), 4, sensor_radius=4, seed=0), transforms)
        readers = [t for t in env.transform if isinstance(t, MAP_TRANSFORMS)]
        assert readers and all(t.in_keys[0] == "known" for t in readers)
        check_env_specs(env, seed=0)
        assert env.rollout(30)["next", "observation"].isfinite().all()


def test_inputs__coarse_maps_add_an_unknown_channel_on_the_known_map():
    full = TransformedEnv(CleaningEnv(draw("...."), 1), make_transforms(cleaner_stack()))
    sensed = TransformedEnv(CleaningEnv(draw("...."), 1, sensor_radius=1), make_transforms(cleaner_stack()))
    d_full, d_sensed = (e.observation_spec["observation"].shape[-1] for e in (full, sensed))
    assert d_sensed - d_full == 2 * 5 * 5  # one more map of 5x5 blocks at each of the 2 scales


def test_tl__unknown_tiles_read_their_own_value():
    env = TransformedEnv(CleaningEnv(draw("...", "..."), 1, sensor_radius=1, sensor_metric="euclidean"),
                         LocalTileRewards())
    td = env.reset()  # Euclidean radius 1 from (0, 0): the diagonal (1, 1) is out of range
    assert td["known"][0].tolist() == [[1, 0, U], [0, U, U]]
    assert td["local_rewards"][0].tolist() == [0.0, -2.0, -2.0, -2.0, -2.0, -2.0, 0.0, -0.5]


def test_tl__unknown_value_must_differ_from_the_tile_rewards():
    env = TransformedEnv(CleaningEnv(draw("..."), 1, sensor_radius=1), LocalTileRewards(reward_unknown=-1.0))
    with pytest.raises(ValueError, match="reward_unknown: expected a value no known tile has"):
        env.reset()


def test_full_grid__unknown_tiles_read_their_own_value():
    env = TransformedEnv(CleaningEnv(draw("...."), 1, sensor_radius=2), FullGridObservation())
    r = env.reset()["full_grid"][0].reshape(4, 3)[:, 2].tolist()
    assert r == [1.0, 0.0, 0.0, -0.5]  # the robot, two dirty tiles in range, one never seen
    bad = TransformedEnv(CleaningEnv(draw("...."), 1, sensor_radius=2), FullGridObservation(reward_unknown=1.0))
    with pytest.raises(ValueError, match="reward_unknown: expected a value other than robot_value"):
        bad.reset()


def _dnut(grid: torch.Tensor, pos: tuple[int, int], backend: str, **kw) -> list[float]:
    t = NearestDirty(in_keys=["known", "position", "map_id"], backend=backend, **kw)
    return t._compute(grid, torch.tensor([pos]), torch.tensor([0]))[0].tolist()


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_dnut__known_dirt_first_then_the_nearest_frontier(backend):
    corridor = known([1, 1, 1, 1, 1, 0],
                     [1, U, U, U, U, U])
    assert _dnut(corridor, (0, 0), backend) == [0.0, 5.0]  # dirt 5 moves away beats the frontier at 1
    corridor[0, 0, 5] = 1
    assert _dnut(corridor, (0, 0), backend) == [1.0, 1.0]  # the unknown (1, 1), one move SE
    assert _dnut(corridor, (0, 0), backend, encoding="step") == pytest.approx([1.0, 1.0, 1 / 3])
    assert _dnut(corridor, (0, 0), backend, metric="euclidean") == [1.0, 1.0]


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_dnut__known_dirt_behind_an_unknown_tile_is_not_reachable(backend):
    # The path tables of the full map would say (0, 2), two moves east: that leaks (0, 1).
    grid = known([1, U, 0],
                 [2, 2, 2])
    assert _dnut(grid, (0, 0), backend) == [0.0, 1.0]
    assert _dnut(grid, (0, 0), backend, encoding="step") == pytest.approx([0.0, 1.0, 1 / 3])


@pytest.mark.parametrize("backend", ["numba", "torch"])
@pytest.mark.parametrize("metric", ["path", "euclidean"])
def test_dnut__no_corner_cutting_leaves_out_frontiers_past_a_blocked_diagonal(backend, metric):
    grid = known([1, 1, 1, U],
                 [1, 1, 2, U],
                 [1, 1, 1, U])
    loose = _dnut(grid, (1, 0), backend, metric=metric, block_corner_cutting=False)
    strict = _dnut(grid, (1, 0), backend, metric=metric, block_corner_cutting=True)
    # By path both reach (0, 3) first (3 moves, ties to the top row); by straight line the
    # loose rule allows (1, 3) (3 tiles away), which no move may enter without corner cutting.
    assert strict == [-1.0, 3.0]
    assert loose == ([-1.0, 3.0] if metric == "path" else [0.0, 3.0])


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_dnut__zeros_once_the_robot_knows_it_is_done(backend):
    assert _dnut(known([1, 1, 2], [2, 1, 2]), (0, 0), backend) == [0.0, 0.0]


def test_dnut__reads_no_path_tables_on_the_known_map():
    env = TransformedEnv(CleaningEnv(load_room("living20"), 1, sensor_radius=4), NearestDirty())
    env.reset()
    assert env.transform.path_tables() is None


def test_dirt_distance__heads_for_the_frontier_when_no_dirt_is_known():
    t = DirtDistance(scale=4.0, in_keys=["known", "position"])
    grid = known([1, 1, 1, 1, 1, 1],
                 [1, U, U, U, U, U])
    out = t.compute(grid, torch.tensor([[0, 0]]))[0].tolist()
    # E (0, 1) and S (1, 0) are one move from (1, 1) as the robot is (0); SE enters it (-1).
    assert out == pytest.approx([0.0, 2.0, 2.0, 2.0, 2.0, 2.0, 0.0, -1.0, 1 / 5])
    grid[0, 0, 5] = 0  # known dirt: the goal again; moving into the unknown reads as blocked
    out = t.compute(grid, torch.tensor([[0, 0]]))[0].tolist()
    assert out == pytest.approx([-1.0, 2.0, 2.0, 2.0, 2.0, 2.0, 0.0, 2.0, 5 / 9])
    assert t.compute(known([1, 1], [2, 2]), torch.tensor([[0, 0]])).abs().sum() == 0


def test_coarse_maps__the_unknown_channel_counts_unseen_tiles():
    t = CoarseMaps(scales=[1, 3], window=1, in_keys=["known", "position"])
    grid = known([0, U, U], [1, 2, U], [1, 1, 1])
    maps = t.compute(grid, torch.tensor([[1, 0]]))[0].reshape(2, 3).tolist()
    assert maps[0] == [0.0, 0.0, 0.0]  # the robot's own tile: clean
    assert maps[1] == pytest.approx([1 / 9, 4 / 9, 1 / 9])  # 3 x 3 around it: 3 outside, 1 obstacle
    grid_maps = CoarseMaps(scales=[1, 3], window=1)
    assert grid_maps.size == 4 and t.size == 6


def test_move_mask__a_move_into_an_unknown_tile_counts_as_possible():
    t = MoveMask(in_keys=["known", "position"])
    mask = t.compute(known([1, 2, U], [1, U, U]), torch.tensor([[0, 0]]))[0].tolist()
    assert mask == [False, False, False, False, False, False, True, True]
    strict = MoveMask(in_keys=["known", "position"], block_corner_cutting=True)
    assert strict.compute(known([1, 2, U], [1, U, U]), torch.tensor([[0, 0]]))[0, 7].item() is False
