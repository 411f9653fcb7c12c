"""The range sensor in the env: exact known maps on hand-drawn rooms, resets, done, specs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torchrl.envs.utils import check_env_specs

from components.env.constants import UNKNOWN
from components.env.env import CleaningEnv
from components.env.maps.rooms import BUILTIN_ROOMS, load_room
from conftest import draw

U = UNKNOWN


def known_after(gmap, actions, **kw) -> list[np.ndarray]:
    """Row 0's known map after the reset and after each action (no auto-reset)."""
    env = CleaningEnv(gmap, 1, max_steps=1000, block_corner_cutting=gmap.block_corner_cutting, **kw)
    td = env.reset()
    out = [td["known"][0].numpy().copy()]
    for a in actions:
        td["action"] = torch.tensor([a])
        td = env.step(td)["next"]
        out.append(td["known"][0].numpy().copy())
    return out


def test_sensor__pillar_hides_the_tile_behind_it_not_the_ones_beside():
    room = draw("......",
                "..#...",
                "......", start=(1, 0))
    (known,) = known_after(room, [], sensor_radius=3, sensor_metric="euclidean")
    assert known.tolist() == [[0, 0, 0, U, U, U],
                              [1, 0, 2, U, U, U],
                              [0, 0, 0, U, U, U]]


@pytest.mark.parametrize("corner, seen", [(False, True), (True, False)])
def test_sensor__ray_through_a_corner_between_two_obstacles_follows_the_diagonal_rule(corner, seen):
    # From (2, 2) the rays to (1, 1) and (0, 0) pass the corner point between (1, 2) and (2, 1):
    # seen when a diagonal move may pass there (the default), hidden with no corner cutting.
    room = draw(".....",
                "..#..",
                ".#...",
                ".....", start=(2, 2), block_corner_cutting=corner)
    (known,) = known_after(room, [], sensor_radius=2, sensor_metric="chebyshev")
    assert known[1, 2] == 2 and known[2, 1] == 2
    assert known[1, 1] == known[0, 0] == (0 if seen else U)


@pytest.mark.parametrize("corner, seen", [(False, True), (True, False)])
def test_sensor__a_tile_hidden_from_its_own_ray_is_seen_on_the_way_to_another(corner, seen):
    # The ray to (1, 2) crosses the obstacle (1, 1); the ray to (1, 3) passes through (1, 2),
    # grazing (1, 1) at a corner: it shows (1, 2) unless grazing an obstacle stops it.
    room = draw(".....",
                ".#...",
                ".....", block_corner_cutting=corner)
    (known,) = known_after(room, [], sensor_radius=3, sensor_metric="chebyshev")
    assert known[1, 2] == (0 if seen else U) and known[1, 3] == (0 if seen else U)


@pytest.mark.parametrize("metric, radius", [("euclidean", 1), ("euclidean", 2), ("euclidean", 3),
                                            ("chebyshev", 1), ("chebyshev", 2)])
def test_sensor__open_room_sees_exactly_the_footprint(metric, radius):
    (known,) = known_after(draw(*["......."] * 6, start=(2, 3)), [], sensor_radius=radius, sensor_metric=metric)
    rows, cols = np.nonzero(known != U)
    dr, dc = rows - 2, cols - 3
    inside = (dr**2 + dc**2 <= radius**2) if metric == "euclidean" else (np.maximum(abs(dr), abs(dc)) <= radius)
    assert inside.all()
    span = range(-radius, radius + 1)
    want = sum(1 for a in span for b in span if 0 <= 2 + a < 6 and 0 <= 3 + b < 7
               and (a * a + b * b <= radius**2 if metric == "euclidean" else True))
    assert rows.size == want


def test_sensor__known_map_grows_with_every_step_and_shows_cleaned_tiles():
    room = draw(".......",
                "...#...",
                "...#...",
                ".......", start=(1, 0))
    frames = known_after(room, [0, 0, 7, 1], sensor_radius=2, sensor_metric="euclidean")  # E, E, SE (into the wall), NE
    assert frames[0].tolist() == [[0, 0, U, U, U, U, U],
                                  [1, 0, 0, U, U, U, U],
                                  [0, 0, U, U, U, U, U],
                                  [0, U, U, U, U, U, U]]
    assert frames[1].tolist() == [[0, 0, 0, U, U, U, U],
                                  [1, 1, 0, 2, U, U, U],
                                  [0, 0, 0, U, U, U, U],
                                  [0, 0, U, U, U, U, U]]
    assert frames[2].tolist() == [[0, 0, 0, 0, U, U, U],
                                  [1, 1, 1, 2, U, U, U],  # (1, 4) lies behind the wall
                                  [0, 0, 0, 2, U, U, U],
                                  [0, 0, 0, U, U, U, U]]
    assert frames[3].tolist() == frames[2].tolist()  # blocked: the same view
    assert frames[4].tolist() == [[0, 0, 0, 1, 0, 0, U],
                                  [1, 1, 1, 2, 0, U, U],  # (1, 4): a diagonal neighbour, seen
                                  [0, 0, 0, 2, U, U, U],
                                  [0, 0, 0, U, U, U, U]]


def test_sensor__padding_reads_as_a_wall_and_hides_what_lies_behind_it():
    small, wide = draw("..", ".."), draw(".....", ".....")
    env = CleaningEnv([small, wide], 2, sensor_radius=4, sensor_metric="chebyshev", seed=0)
    td = env.reset()
    assert td["known"][0].tolist() == [[1, 0, 2, U, U], [0, 0, 2, U, U]]
    assert td["known"][1].tolist() == [[1, 0, 0, 0, 0], [0, 0, 0, 0, 0]]


def test_sensor__a_free_tile_the_start_cannot_reach_is_never_seen():
    # (0, 4) is free but walled off: the grid makes it an obstacle; no ray reaches it, since a
    # ray that reaches a tile passes only free tiles, which would make it reachable.
    pocket = draw("...#.",
                  "...##")
    env = CleaningEnv(pocket, 1, sensor_radius=4, sensor_metric="chebyshev")
    td = env.reset()
    for a in (0, 0):
        td["action"] = torch.tensor([a])
        td = env.step(td)["next"]
    assert td["grid"][0, 0, 4] == 2 and td["known"][0, 0, 4] == U
    assert td["known"][0].tolist() == [[1, 1, 1, 2, U], [0, 0, 0, 2, U]]  # (1, 4): behind (0, 3)


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_sensor__reset_mask_resets_only_its_rows(backend):
    room = draw("........", "........", "........", start=(1, 0))
    env = CleaningEnv(room, 3, sensor_radius=1, sensor_metric="euclidean", backend=backend, seed=0)
    start = env.reset()["known"].clone()
    td = env.reset()
    for _ in range(3):
        td["action"] = torch.zeros(3, dtype=torch.long)
        td = env.step(td)["next"]
    walked = td["known"].clone()
    assert not torch.equal(walked[1], start[1])
    td["_reset"] = torch.tensor([[True], [False], [True]])
    out = env.reset(td)
    assert torch.equal(out["known"][0], start[0]) and torch.equal(out["known"][2], start[2])
    assert torch.equal(out["known"][1], walked[1]) and torch.equal(env._known[1], walked[1])


def test_sensor__step_and_maybe_reset_keeps_the_terminal_known_map():
    env = CleaningEnv(draw("..", ".."), 2, sensor_radius=1, sensor_metric="euclidean")
    td = env.reset()
    for actions in ((0, 6), (6, 0), (4, 4)):  # row 0 cleans all; row 1 ends on a revisit
        td["action"] = torch.tensor(actions)
        out, td = env.step_and_maybe_reset(td)
    assert out["next", "known_done"].squeeze(-1).tolist() == [True, False]
    assert (out["next", "known"][0] == 1).all()
    assert td["known"][0].tolist() == [[1, 0], [0, U]] and td["known"][1].tolist() == [[1, 0], [1, 1]]


def test_sensor__known_done_is_terminated_when_the_sensor_sees_every_neighbour():
    room = draw("...", "...", start=(0, 0))
    env = CleaningEnv(room, 1, sensor_radius=1, sensor_metric="chebyshev", max_steps=100)
    td = env.reset()
    assert not td["known_done"].item()
    for a in (0, 0, 6, 4, 4):  # E, E, S, W, W: the last step cleans the last tile
        td["action"] = torch.tensor([a])
        td = env.step(td)["next"]
        assert td["known_done"].item() == td["terminated"].item()
    assert td["known_done"].item()


@pytest.mark.parametrize("action, knows", [(7, True), (0, False)])
def test_sensor__euclidean_radius_one_knows_it_is_done_only_once_its_bumper_felt_the_diagonal(action, knows):
    # One free tile; its diagonal (1, 1) is out of a 1-tile disc. Driving into it (SE) marks it;
    # driving into a known wall (E) does not, and the robot cannot tell it is done.
    room = draw(".#", "##")
    env = CleaningEnv(room, 1, sensor_radius=1, sensor_metric="euclidean", max_steps=100)
    td = env.reset()
    assert td["known"][0].tolist() == [[1, 2], [2, U]] and not td["known_done"].item()
    td["action"] = torch.tensor([action])
    td = env.step(td)["next"]
    assert td["terminated"].item() and td["collision"].item()
    assert td["known_done"].item() is knows
    assert td["known"][0, 1, 1].item() == (2 if knows else U)


def test_sensor__a_one_tile_room_is_known_done_at_reset_before_terminating():
    env = CleaningEnv(draw(".#", "##"), 1, sensor_radius=1, sensor_metric="chebyshev")
    td = env.reset()
    assert td["known_done"].item() and not td["terminated"].item() and td["dirty_left"].item() == 0


def test_sensor__no_corner_cutting_leaves_no_frontier_through_a_blocked_diagonal():
    room = draw(".#", "##", block_corner_cutting=True)
    env = CleaningEnv(room, 1, sensor_radius=1, sensor_metric="euclidean", block_corner_cutting=True)
    assert env.reset()["known_done"].item()  # the unknown diagonal cannot be entered


@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_sensor__check_env_specs_passes_with_the_sensor_on(backend):
    env = CleaningEnv([draw("....#", ".#...", "....."), draw("..", "..")], 16, sensor_radius=2, sensor_metric="euclidean",
                      backend=backend, map_sampling="random", start="random", max_steps=7, seed=0)
    check_env_specs(env, seed=0)
    spec = env.observation_spec
    assert spec["known"].dtype == torch.int8 and spec["known"].shape == (16, 3, 5)
    assert spec["known"].space.low.min() == 0 and spec["known"].space.high.max() == UNKNOWN
    assert spec["known_done"].shape == (16, 1) and spec["known_done"].dtype == torch.bool


#: The env's keys before the sensor existed: ``sensor_radius=None`` must keep exactly these.
FULL_MAP_KEYS = {"grid", "position", "heading", "map_id", "step_count", "tile_reward", "turns", "distance",
                 "collision", "new_tile", "dirty_left"}


def test_sensor__off_by_default_with_no_new_keys():
    env = CleaningEnv(draw("...", "..."), 2)
    assert env.sensor is None and env.sensor_radius is None
    assert set(env.observation_spec.keys()) == FULL_MAP_KEYS
    assert "known" not in env.reset().keys()


@pytest.mark.parametrize("kw, match", [({"sensor_radius": 0}, "sensor_radius: expected an integer >= 1"),
                                       ({"sensor_radius": 2.0}, "sensor_radius: expected an integer >= 1"),
                                       ({"sensor_metric": "square"}, "sensor_metric: expected one of")])
def test_sensor__bad_settings_say_what_is_expected(kw, match):
    with pytest.raises(ValueError, match=match):
        CleaningEnv(draw("..."), 1, **kw)


def _replay(env: CleaningEnv, actions: np.ndarray):
    td = env.reset()
    out = []
    for a in actions:
        td["action"] = torch.from_numpy(a)
        step, td = env.step_and_maybe_reset(td)
        out.append(step.exclude("action"))
    return torch.stack(out)


@pytest.mark.parametrize("room", BUILTIN_ROOMS)
@pytest.mark.parametrize("backend", ["numba", "torch"])
def test_sensor__every_built_in_room_runs_the_same_with_and_without_the_sensor(room, backend):
    """The sensor only adds keys: every key of the full-map env, resets included, is identical."""
    actions = np.random.default_rng(7).integers(0, 8, size=(150, 4))
    kw = dict(max_steps=40, start="random", seed=3, backend=backend)
    full = _replay(CleaningEnv(load_room(room), 4, **kw), actions)
    assert set(full.keys()) == FULL_MAP_KEYS | {"done", "terminated", "truncated", "next"}
    for radius, metric in ((1, "euclidean"), (4, "euclidean"), (2, "chebyshev")):
        sensed = _replay(CleaningEnv(load_room(room), 4, sensor_radius=radius, sensor_metric=metric, **kw), actions)
        for key in full.keys(True, True):
            assert torch.equal(full[key], sensed[key]), (radius, metric, key)
        assert {"known", "known_done"} <= set(sensed["next"].keys())
