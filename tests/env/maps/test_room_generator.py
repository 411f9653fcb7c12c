"""The random room generator: seeded, always connected, within its size range."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.maps.generator import RoomGenerator, connected_free, generate_room
from components.env.maps.grid_map import reachable_mask


def test_same_seed_same_room() -> None:
    kwargs = {"height": (10, 20), "width": (12, 24), "partitions": (1, 3), "furniture_density": 0.15}
    first, again = generate_room(42, **kwargs), generate_room(np.random.default_rng(42), **kwargs)
    assert first == again
    np.testing.assert_array_equal(first.obstacles, again.obstacles)
    others = {generate_room(seed, **kwargs) for seed in range(10)}
    assert len(others) == 10


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), h_min=st.integers(1, 24), h_extra=st.integers(0, 8),
       w_min=st.integers(1, 24), w_extra=st.integers(0, 8), partitions=st.integers(0, 5),
       density=st.floats(0.0, 0.5), size_max=st.integers(1, 4), door=st.integers(1, 3))
def test_always_connected_and_within_size(seed: int, h_min: int, h_extra: int, w_min: int, w_extra: int,
                                          partitions: int, density: float, size_max: int, door: int) -> None:
    gmap = generate_room(seed, height=(h_min, h_min + h_extra), width=(w_min, w_min + w_extra),
                         partitions=partitions, furniture_density=density, furniture_size=(1, size_max),
                         door_width=door)
    assert h_min <= gmap.height <= h_min + h_extra
    assert w_min <= gmap.width <= w_min + w_extra
    assert not gmap.obstacles[gmap.start]
    assert gmap.unreachable == []
    strict = reachable_mask(gmap.obstacles, gmap.start, block_corner_cutting=True)
    np.testing.assert_array_equal(strict, ~gmap.obstacles)


def test_partitions_draw_walls_with_doors() -> None:
    gmap = generate_room(3, height=20, width=30, partitions=1, furniture_density=0.0, min_room_size=4)
    full_rows = [r for r in range(20) if gmap.obstacles[r].sum() >= 28]
    full_cols = [c for c in range(30) if gmap.obstacles[:, c].sum() >= 18]
    assert len(full_rows) + len(full_cols) == 1  # one wall, all but its door blocked
    line = gmap.obstacles[full_rows[0]] if full_rows else gmap.obstacles[:, full_cols[0]]
    assert (~line).sum() == 2  # a two-tile door
    assert gmap.unreachable == []


def test_furniture_density_is_reached() -> None:
    gmap = generate_room(5, height=20, width=20, furniture_density=0.2)
    assert 0.18 <= gmap.obstacles.mean() <= 0.25
    assert not generate_room(5, height=20, width=20, furniture_density=0.0).obstacles.any()


def test_first_free_tile_start_and_default_name() -> None:
    gmap = generate_room(1, height=6, width=9, furniture_density=0.3, random_start=False)
    assert gmap.start == tuple(int(v) for v in np.argwhere(~gmap.obstacles)[0])
    assert gmap.heading == 0
    assert gmap.name == "generated6x9"
    assert generate_room(1, height=6, width=9, name="lab").name == "lab"


def test_connected_free_finds_components() -> None:
    obstacles = np.array([[0, 1, 0], [1, 1, 0], [0, 0, 0]], dtype=bool)
    np.testing.assert_array_equal(connected_free(obstacles), [[1, 0, 0], [0, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(connected_free(obstacles, (2, 0)), [[0, 0, 1], [0, 0, 1], [1, 1, 1]])


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"height": 0}, "expected height as an int >= 1"),
        ({"width": (9, 5)}, "min <= max, got (9, 5)"),
        ({"width": "wide"}, "expected width"),
        ({"partitions": -1}, "expected partitions as an int >= 0"),
        ({"furniture_density": 0.95}, "expected furniture_density as a number in [0, 0.9] or a (min, max) pair of them, got 0.95"),
        ({"furniture_size": (0, 2)}, "furniture_size"),
        ({"door_width": 0}, "expected door_width as an int >= 1, got 0"),
        ({"min_room_size": 2.5}, "min_room_size"),
    ],
)
def test_bad_arguments(kwargs: dict, words: str) -> None:
    with pytest.raises(ValueError) as info:
        generate_room(0, **kwargs)
    assert words in str(info.value)
    with pytest.raises(ValueError):
        RoomGenerator(**kwargs)


def test_bad_rng() -> None:
    with pytest.raises(ValueError, match="expected rng"):
        generate_room("seed")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="expected rng"):
        generate_room(-1)


def test_room_generator_from_config_lists() -> None:
    gen = RoomGenerator(height=[8, 12], width=[14, 16], partitions=[0, 2], furniture_density=0.1)
    assert gen.height == (8, 12)
    assert gen.partitions == (0, 2)
    rng = np.random.default_rng(7)
    rooms = [gen(rng) for _ in range(5)]
    assert all(8 <= m.height <= 12 and 14 <= m.width <= 16 for m in rooms)
    assert all(m.unreachable == [] for m in rooms)
    assert gen(7) == generate_room(7, **gen.kwargs())
    assert len(set(rooms)) == 5
