"""Built-in rooms: they load, have the size their name says, and every free tile is reachable."""

from __future__ import annotations

import re

import numpy as np
import pytest

from components.env.maps.errors import MapError
from components.env.maps.grid_map import reachable_mask
from components.env.maps.rooms import BUILTIN_ROOMS, load_room, room_text
from components.env.maps.text_format import parse_text, to_text


def named_size(name: str) -> tuple[int, int]:
    match = re.search(r"(\d+)(?:x(\d+))?$", name)
    assert match is not None, name
    h = int(match.group(1))
    return h, int(match.group(2) or h)


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_room_loads_with_the_size_in_its_name(name: str) -> None:
    gmap = load_room(name)
    assert gmap.name == name
    assert gmap.shape == named_size(name)
    assert not gmap.obstacles[gmap.start]


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_every_free_tile_is_reachable_with_either_diagonal_rule(name: str) -> None:
    gmap = load_room(name)
    assert gmap.unreachable == []
    assert gmap.reachable_tiles == gmap.free_tiles
    strict = reachable_mask(gmap.obstacles, gmap.start, block_corner_cutting=True)
    np.testing.assert_array_equal(strict, ~gmap.obstacles)


@pytest.mark.parametrize("name", BUILTIN_ROOMS)
def test_room_file_round_trips(name: str) -> None:
    gmap = load_room(name)
    assert parse_text(to_text(gmap)) == gmap
    assert parse_text(room_text(name)) == gmap


def test_empty5x5_is_the_papers_room() -> None:
    gmap = load_room("empty5x5")
    assert gmap.shape == (5, 5)
    assert not gmap.obstacles.any()
    assert (gmap.start, gmap.heading) == ((0, 0), 0)
    assert gmap.lower_bound_m == pytest.approx(12.0)


def test_living20_is_furnished_and_the_edge_is_the_wall() -> None:
    gmap = load_room("living20")
    assert gmap.shape == (20, 20)
    assert 0.08 < gmap.obstacles.mean() < 0.25  # furniture, not an empty room
    obstacles = gmap.obstacles
    border = np.concatenate([obstacles[0], obstacles[-1], obstacles[:, 0], obstacles[:, -1]])
    assert border.mean() < 0.5  # no drawn outer wall
    assert gmap.obstacles[1:-1, 1:-1].any()  # furniture in the middle too


def test_rooms_cover_several_shapes() -> None:
    shapes = {load_room(name).shape for name in BUILTIN_ROOMS}
    assert len(shapes) == len(BUILTIN_ROOMS)
    assert sum(h != w for h, w in shapes) >= 5
    apartment = load_room("apartment24x32").obstacles
    assert apartment[:, 13].sum() >= 20  # an inner wall with a door
    assert not apartment[:, 13].all()


def test_unknown_room_lists_the_names() -> None:
    with pytest.raises(MapError, match=r"unknown room 'attic'; expected one of: empty5x5, living20") as info:
        load_room("attic")
    for name in BUILTIN_ROOMS:
        assert name in str(info.value)
