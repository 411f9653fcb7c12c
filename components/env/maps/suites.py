"""Named suites of evaluation rooms (``env.map=suite:<name>``), and the seeds training may use.

A suite is a fixed list of rooms: generated rooms, each drawn from its *own* seed (so
room 17 is the same whether or not rooms 0-16 were built), followed by built-in rooms.
The size, furniture density and number of inner walls of a generated room are drawn
from its seed too, then :func:`~components.env.maps.generator.generate_room` builds it.
A generated room is named ``gen-<seed>-<H>x<W>``.

=========  ==========================================================================
suite      rooms
=========  ==========================================================================
``test``   100 generated rooms (seeds 1_000_000_000..1_000_000_099): 8..32 rows and
           columns, furniture density 0..0.2, 0..5 inner walls with 2-tile doors (1 to
           6 sub-rooms; fewer where sub-rooms would get thinner than 3 tiles), random
           start; then every built-in room (:data:`BUILTIN_ROOMS`): 108 rooms
``dev``    40 generated rooms (seeds 1_000_002_000..1_000_002_039) drawn like ``test``'s,
           no built-in room: for choosing settings, so ``test`` stays unseen until the end
``smoke``  4 small generated rooms (seeds 1_000_001_000..1_000_001_003, 6..10 tiles a
           side, at most 2 inner walls) and ``empty5x5``: for fast tests
``builtin`` every built-in room
``styles`` 7 rooms of other styles than the generator's, in all three map formats
           (:data:`STYLES_DIR`): two flats with rooms and 1-2 tile doors, an L-shaped
           one, a pillar hall and a lab (text and ROS), a corridor maze and a studio
           (MovingAI), a furnished flat (ROS): for judging how a policy generalises
``unknown`` 6 floor plans drawn for the online planners (issue 26), none of them tuned on:
           a flat off a corridor and an office floor (text), a loft with pillars
           (MovingAI), a school wing (text), a house and a clinic (ROS, 0.05 m pixels,
           0.15 m walls): rooms behind doors, the setting where not knowing costs most
=========  ==========================================================================

Training never sees a suite room: room ``i`` of a training bank (``env.map=generated``,
run seed ``s``) is drawn from seed ``s * TRAINING_SEED_STRIDE + i``
(:func:`training_room_seeds`), and every suite seed is at least :data:`SUITE_SEED_FLOOR`,
which no allowed training setting reaches.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from components.env.maps.errors import MapError
from components.env.maps.generator import generate_room
from components.env.maps.grid_map import GridMap
from components.env.maps.loader import load_map
from components.env.maps.rooms import BUILTIN_ROOMS, load_room

#: ``env.map`` values that name a suite start with this.
SUITE_PREFIX = "suite:"
#: Every suite seed is at least this; training seeds stay below it.
SUITE_SEED_FLOOR = 1_000_000_000
#: Training room ``i`` of run seed ``s`` has seed ``s * TRAINING_SEED_STRIDE + i``.
TRAINING_SEED_STRIDE = 100_000
#: The map files of ``suite:styles``.
STYLES_DIR = Path(__file__).resolve().parent / "styles"


@dataclass(frozen=True)
class Suite:
    """A named, fixed list of rooms.

    Attributes:
        name: the suite's name (``env.map=suite:<name>``).
        seeds: one generated room per seed, in this order.
        height, width: inclusive ranges the room's rows and columns are drawn from.
        density: range of the furniture density (share of the free floor), drawn uniformly.
        walls: inclusive range of the number of inner walls (sub-rooms = walls + 1).
        builtin: built-in rooms that follow the generated ones.
        files: map files in :data:`STYLES_DIR` that follow the built-in rooms.
    """

    name: str
    seeds: range = range(0)
    height: tuple[int, int] = (8, 32)
    width: tuple[int, int] = (8, 32)
    density: tuple[float, float] = (0.0, 0.2)
    walls: tuple[int, int] = (0, 5)
    builtin: tuple[str, ...] = ()
    files: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if len(self.seeds) and min(self.seeds) < SUITE_SEED_FLOOR:
            raise ValueError(f"suite {self.name!r}: expected seeds >= {SUITE_SEED_FLOOR} (training seeds lie "
                             f"below), got {min(self.seeds)}")
        unknown = [n for n in self.builtin if n not in BUILTIN_ROOMS]
        if unknown:
            raise ValueError(f"suite {self.name!r}: unknown built-in room {unknown[0]!r}; expected names "
                             f"from {list(BUILTIN_ROOMS)}")

    def __len__(self) -> int:
        return len(self.seeds) + len(self.builtin) + len(self.files)

    def room(self, seed: int) -> GridMap:
        """The generated room of ``seed``: its size, density and walls drawn from that seed."""
        rng = np.random.default_rng(seed)
        h = int(rng.integers(self.height[0], self.height[1] + 1))
        w = int(rng.integers(self.width[0], self.width[1] + 1))
        density = float(rng.uniform(*self.density))
        walls = int(rng.integers(self.walls[0], self.walls[1] + 1))
        return generate_room(rng, height=h, width=w, partitions=walls, furniture_density=density,
                             name=f"gen-{seed}-{h}x{w}")

    def rooms(self) -> tuple[GridMap, ...]:
        """Every room of the suite, generated ones first (built fresh; see :func:`suite_rooms`)."""
        return (tuple(self.room(s) for s in self.seeds) + tuple(load_room(n) for n in self.builtin)
                + tuple(load_map(STYLES_DIR / f) for f in self.files))


#: The suites ``env.map=suite:<name>`` may name.
SUITES: dict[str, Suite] = {
    "test": Suite("test", range(SUITE_SEED_FLOOR, SUITE_SEED_FLOOR + 100), builtin=BUILTIN_ROOMS),
    "dev": Suite("dev", range(SUITE_SEED_FLOOR + 2000, SUITE_SEED_FLOOR + 2040)),
    "smoke": Suite("smoke", range(SUITE_SEED_FLOOR + 1000, SUITE_SEED_FLOOR + 1004), height=(6, 10),
                   width=(6, 10), walls=(0, 2), builtin=("empty5x5",)),
    "builtin": Suite("builtin", builtin=BUILTIN_ROOMS),
    "styles": Suite("styles", files=("flat_two_bedroom.txt", "flat_l_shaped.txt", "pillar_hall.txt", "lab.yaml",
                                     "corridor_maze.map", "studio.map", "flat.yaml")),
    "unknown": Suite("unknown", files=("unknown_corridor_flat.txt", "unknown_office_floor.txt", "unknown_loft.map",
                                       "unknown_school.txt", "unknown_house.yaml", "unknown_clinic.yaml")),
}


def is_suite(spec: object) -> bool:
    """Whether an ``env.map`` value names a suite (``suite:<name>``)."""
    return isinstance(spec, str) and spec.startswith(SUITE_PREFIX)


def get_suite(name: str) -> Suite:
    """The suite ``name`` (with or without the ``suite:`` prefix).

    Raises:
        MapError: no such suite.
    """
    key = name[len(SUITE_PREFIX):] if is_suite(name) else name
    if key not in SUITES:
        raise MapError(f"unknown suite {name!r}; expected suite:<name> with a name from {sorted(SUITES)}")
    return SUITES[key]


@cache
def _cached_rooms(name: str) -> tuple[GridMap, ...]:
    return SUITES[name].rooms()


def suite_rooms(name: str) -> tuple[GridMap, ...]:
    """The rooms of suite ``name`` (cached; maps are immutable).

    Raises:
        MapError: no such suite.
    """
    return _cached_rooms(get_suite(name).name)


def suite_seeds() -> list[range]:
    """The seed ranges of every registered suite."""
    return [s.seeds for s in SUITES.values() if len(s.seeds)]


def training_room_seeds(seed: int, bank: int) -> range:
    """The seeds of a training bank's rooms: ``seed * TRAINING_SEED_STRIDE + i`` for ``i < bank``.

    Banks of different run seeds never share a room, and no bank reaches a suite's seeds.

    Raises:
        ValueError: ``seed`` or ``bank`` out of range (the message says which, and the limits).
    """
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: expected an int >= 0 for generated training rooms, got {seed!r}")
    if isinstance(bank, bool) or not isinstance(bank, int) or not 1 <= bank <= TRAINING_SEED_STRIDE:
        raise ValueError(f"env.generator_bank: expected an int in 1..{TRAINING_SEED_STRIDE}, got {bank!r}")
    seeds = range(seed * TRAINING_SEED_STRIDE, seed * TRAINING_SEED_STRIDE + bank)
    if seeds.stop > SUITE_SEED_FLOOR:
        raise ValueError(f"seed: expected < {SUITE_SEED_FLOOR // TRAINING_SEED_STRIDE} with env.map=generated "
                         f"(higher seeds would reach the evaluation suites' room seeds), got {seed}")
    return seeds
