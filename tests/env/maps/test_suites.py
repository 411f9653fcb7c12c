"""Room suites: fixed, deterministic rooms from their own seeds, never a training room's seed."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from components.env.maps.errors import MapError
from components.env.maps.rooms import BUILTIN_ROOMS
from components.env.maps.suites import (SUITE_SEED_FLOOR, SUITES, Suite, get_suite, suite_rooms,
                                        training_room_seeds)


def test_suite__smoke_rooms_are_the_same_twice_with_stable_names():
    first, again = SUITES["smoke"].rooms(), SUITES["smoke"].rooms()
    assert [m.name for m in first] == [m.name for m in again]
    assert [m.name for m in first][:2] == ["gen-1000001000-6x6", "gen-1000001001-8x10"]
    for a, b in zip(first, again):
        np.testing.assert_array_equal(a.obstacles, b.obstacles)
        assert a.start == b.start and a.heading == b.heading
    assert suite_rooms("suite:smoke") == first and first[-1].name == "empty5x5"


def test_suite__a_room_depends_only_on_its_own_seed():
    suite = SUITES["test"]
    tail = Suite("tail", range(suite.seeds[17], suite.seeds[20]))  # starts at room 17, same settings
    assert [m.name for m in tail.rooms()] == [m.name for m in suite_rooms("test")[17:20]]
    assert tail.rooms() == suite_rooms("test")[17:20]


def test_suite__test_has_100_generated_rooms_in_range_then_the_builtin_rooms():
    rooms = suite_rooms("test")
    generated, builtin = rooms[:100], rooms[100:]
    assert [m.name for m in builtin] == list(BUILTIN_ROOMS)
    assert len({m.name for m in rooms}) == len(rooms) == 108
    for seed, room in zip(range(SUITE_SEED_FLOOR, SUITE_SEED_FLOOR + 100), generated):
        assert re.fullmatch(rf"gen-{seed}-{room.height}x{room.width}", room.name)
        assert 8 <= room.height <= 32 and 8 <= room.width <= 32
        assert room.unreachable == []
    shares = [1 - m.free_tiles / (m.height * m.width) for m in generated]
    assert min(shares) < 0.03 and 0.2 < max(shares) < 0.4  # furniture 0..0.2 of the floor, plus walls
    assert len({m.shape for m in generated}) > 50


def test_suite__unknown_names_say_which_exist():
    with pytest.raises(MapError, match=r"unknown suite 'suite:nope'.*'builtin', 'dev', 'smoke', 'styles', 'test'"):
        get_suite("suite:nope")


def test_suite__refuses_seeds_that_training_could_reach():
    with pytest.raises(ValueError, match="expected seeds >= 1000000000"):
        Suite("bad", range(5, 10))


def test_training_room_seeds__disjoint_per_run_seed_and_from_every_suite():
    banks = [set(training_room_seeds(s, 256)) for s in range(0, 10_000, 997)] + [set(training_room_seeds(9999, 100_000))]
    for i, bank in enumerate(banks):
        assert all(bank.isdisjoint(other) for other in banks[i + 1:])
        assert all(bank.isdisjoint(seeds) for seeds in (s.seeds for s in SUITES.values()))


@pytest.mark.parametrize("seed,bank,message", [
    (10_000, 1, "seed: expected < 10000 with env.map=generated"),
    (-1, 4, "seed: expected an int >= 0"),
    (0, 100_001, r"env.generator_bank: expected an int in 1..100000"),
    (0, 0, r"env.generator_bank: expected an int in 1..100000"),
])
def test_training_room_seeds__refuses_settings_that_reach_the_suites(seed, bank, message):
    with pytest.raises(ValueError, match=message):
        training_room_seeds(seed, bank)


def test_suite__styles_holds_every_map_format_each_room_one_connected_floor():
    from components.env.maps.suites import STYLES_DIR

    rooms = suite_rooms("styles")
    files = SUITES["styles"].files
    assert len(rooms) == len(files) == 7
    assert {Path(f).suffix for f in files} == {".txt", ".yaml", ".map"}  # text, ROS and MovingAI
    assert all((STYLES_DIR / f).is_file() for f in files)
    for room, name in zip(rooms, files):
        assert room.name == Path(name).stem
        assert room.reachable_tiles == int((~room.obstacles).sum())  # no floor the robot cannot reach
