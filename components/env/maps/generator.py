"""Seeded random rooms: inner walls with doors, rectangular furniture, always connected.

A room is built in three steps, all drawn from one ``numpy.random.Generator``:

1. **Walls.** The room is split recursively (binary space partition) by 1-tile walls,
   each with a door of ``door_width`` tiles; no sub-room gets thinner than
   ``min_room_size``. A wall that still cuts a part off (a door that ended up against a
   later wall) gets one more opening, so the free tiles are connected.
2. **Furniture.** Rectangles of ``furniture_size`` tiles are dropped at random on free
   tiles until they cover ``furniture_density`` of the free floor; a block that would
   cut any free tile off from the rest is taken away again.
3. **Start.** A random free tile (or the first in reading order), facing east.

Connectivity is checked with 4-neighbours, so every free tile is reachable from the
start with and without the no-corner-cutting rule. The same seed gives the same room.
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from components.env.maps.grid_map import GridMap

IntRange = int | tuple[int, int]
_STRAIGHT = ((0, 1), (1, 0))


def _is_int(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _as_range(value: Any, what: str, low: int) -> tuple[int, int]:
    """``value`` (an int or a ``(min, max)`` pair) as a checked ``(min, max)`` pair."""
    if _is_int(value):
        pair: tuple[Any, ...] = (value, value)
    elif isinstance(value, Iterable) and not isinstance(value, (str, bytes)):
        pair = tuple(value)
    else:
        pair = (value,)
    if len(pair) != 2 or not all(_is_int(v) for v in pair) or not low <= pair[0] <= pair[1]:
        raise ValueError(f"expected {what} as an int >= {low} or a (min, max) pair with "
                         f"{low} <= min <= max, got {value!r}")
    return int(pair[0]), int(pair[1])


def _check_settings(height: Any, width: Any, partitions: Any, furniture_density: Any,
                    furniture_size: Any, door_width: Any, min_room_size: Any) -> dict[str, Any]:
    """The generator settings, checked, with every range as a ``(min, max)`` pair."""
    for key, value in (("door_width", door_width), ("min_room_size", min_room_size)):
        if not (_is_int(value) and value >= 1):
            raise ValueError(f"expected {key} as an int >= 1, got {value!r}")
    density = _density_range(furniture_density)
    return {"height": _as_range(height, "height", 1), "width": _as_range(width, "width", 1),
            "partitions": _as_range(partitions, "partitions", 0),
            "furniture_size": _as_range(furniture_size, "furniture_size", 1),
            "furniture_density": density, "door_width": int(door_width),
            "min_room_size": int(min_room_size)}


def _density_range(value: Any) -> float | tuple[float, float]:
    """A furniture density, or a ``(min, max)`` range to draw it from, each in [0, 0.9]."""
    real = lambda v: isinstance(v, numbers.Real) and not isinstance(v, bool) and 0.0 <= v <= 0.9  # noqa: E731
    if real(value):
        return float(value)
    pair = tuple(value) if isinstance(value, Iterable) and not isinstance(value, (str, bytes)) else ()
    if len(pair) == 2 and all(real(v) for v in pair) and pair[0] <= pair[1]:
        return float(pair[0]), float(pair[1])
    raise ValueError(f"expected furniture_density as a number in [0, 0.9] or a (min, max) pair of them, "
                     f"got {value!r}")


def _as_rng(rng: np.random.Generator | int) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if _is_int(rng) and rng >= 0:
        return np.random.default_rng(int(rng))
    raise ValueError(f"expected rng as a numpy.random.Generator or a seed int >= 0, got {rng!r}")


def _draw(rng: np.random.Generator, bounds: tuple[int, int]) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


def connected_free(obstacles: np.ndarray, seed: tuple[int, int] | None = None) -> np.ndarray:
    """bool ``[H, W]``: free tiles 4-connected to ``seed`` (default the first free tile)."""
    free = ~obstacles
    reach = np.zeros_like(free)
    if seed is None:
        flat = np.flatnonzero(free)
        if flat.size == 0:
            return reach
        seed = divmod(int(flat[0]), free.shape[1])
    reach[seed] = free[seed]
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown &= free
        if (grown == reach).all():
            return reach
        reach = grown


def _split_walls(obstacles: np.ndarray, rng: np.random.Generator, n_walls: int, min_room: int,
                 door_width: int) -> None:
    """Draw ``n_walls`` walls with doors into ``obstacles`` (in place), fewer if rooms get too small."""
    regions = [(0, 0, obstacles.shape[0], obstacles.shape[1])]  # r0, c0, r1, c1 (exclusive ends)
    for _ in range(n_walls):
        splittable = [(i, axis) for i, (r0, c0, r1, c1) in enumerate(regions)
                      for axis, length in ((0, r1 - r0), (1, c1 - c0)) if length >= 2 * min_room + 1]
        if not splittable:
            return
        weights = np.array([(regions[i][2 + axis] - regions[i][axis]) for i, axis in splittable], float)
        index, axis = splittable[int(rng.choice(len(splittable), p=weights / weights.sum()))]
        r0, c0, r1, c1 = regions.pop(index)
        lo, hi = (r0, r1) if axis == 0 else (c0, c1)
        at = int(rng.integers(lo + min_room, hi - min_room))
        span = (c0, c1) if axis == 0 else (r0, r1)
        width = min(door_width, span[1] - span[0])
        door = int(rng.integers(span[0], span[1] - width + 1))
        if axis == 0:
            obstacles[at, c0:c1] = True
            obstacles[at, door:door + width] = False
            regions += [(r0, c0, at, c1), (at + 1, c0, r1, c1)]
        else:
            obstacles[r0:r1, at] = True
            obstacles[door:door + width, at] = False
            regions += [(r0, c0, r1, at), (r0, at + 1, r1, c1)]


def _openings(obstacles: np.ndarray, reach: np.ndarray) -> list[np.ndarray]:
    """Obstacle tiles that could be opened to grow ``reach``, best kind first.

    The kinds: a wall tile with ``reach`` on one side and an unreached free tile straight
    across; one with both as any 4-neighbours; any obstacle next to ``reach``.
    """
    h, w = obstacles.shape
    inside, outside = np.pad(reach, 1), np.pad(~obstacles & ~reach, 1)

    def shifted(mask: np.ndarray, dr: int, dc: int) -> np.ndarray:
        return mask[1 + dr:1 + dr + h, 1 + dc:1 + dc + w]

    straight = np.zeros_like(obstacles)
    for dr, dc in _STRAIGHT:
        straight |= shifted(inside, dr, dc) & shifted(outside, -dr, -dc)
        straight |= shifted(inside, -dr, -dc) & shifted(outside, dr, dc)
    steps = ((0, 1), (1, 0), (0, -1), (-1, 0))
    near_inside = np.logical_or.reduce([shifted(inside, dr, dc) for dr, dc in steps])
    near_outside = np.logical_or.reduce([shifted(outside, dr, dc) for dr, dc in steps])
    return [straight & obstacles, near_inside & near_outside & obstacles, near_inside & obstacles]


def _connect(obstacles: np.ndarray, rng: np.random.Generator) -> None:
    """Open wall tiles (in place) until all free tiles are 4-connected."""
    while True:
        reach = connected_free(obstacles)
        if (reach == ~obstacles).all():
            return
        for mask in _openings(obstacles, reach):
            candidates = np.argwhere(mask)
            if len(candidates):
                obstacles[tuple(candidates[int(rng.integers(len(candidates)))])] = False
                break


def _furnish(obstacles: np.ndarray, rng: np.random.Generator, density: float,
             size: tuple[int, int]) -> None:
    """Drop furniture blocks (in place) until ``density`` of the free floor is covered."""
    h, w = obstacles.shape
    target = round(density * int((~obstacles).sum()))
    placed = 0
    for _ in range(30 + 10 * target):
        if placed >= target:
            return
        bh, bw = min(_draw(rng, size), h), min(_draw(rng, size), w)
        r, c = int(rng.integers(0, h - bh + 1)), int(rng.integers(0, w - bw + 1))
        block = obstacles[r:r + bh, c:c + bw]
        if block.any() or int((~obstacles).sum()) - bh * bw < 1:
            continue
        block[...] = True
        if (connected_free(obstacles) == ~obstacles).all():
            placed += bh * bw
        else:
            block[...] = False


def generate_room(rng: np.random.Generator | int, height: IntRange = (8, 20), width: IntRange = (8, 20),
                  partitions: IntRange = 0, furniture_density: float | tuple[float, float] = 0.1,
                  furniture_size: IntRange = (1, 3), door_width: int = 2, min_room_size: int = 3,
                  random_start: bool = True, name: str | None = None,
                  block_corner_cutting: bool = False) -> GridMap:
    """A random, fully connected room.

    Args:
        rng: A generator, or a seed for ``numpy.random.default_rng``.
        height: Rows, or an inclusive ``(min, max)`` range to draw from.
        width: Columns, or an inclusive ``(min, max)`` range.
        partitions: Number of inner walls (each splits a sub-room in two, with a door),
            or a range; fewer are drawn when the sub-rooms would get too small.
        furniture_density: Fraction of the free floor to cover with furniture, in [0, 0.9],
            or a ``(min, max)`` range to draw it from uniformly.
        furniture_size: Side length in tiles of a furniture block, or a range.
        door_width: Door width in tiles (>= 1).
        min_room_size: The thinnest a sub-room may get, in tiles (>= 1).
        random_start: Start on a random free tile; otherwise on the first in reading order.
        name: Map name; default ``"generated{H}x{W}"``.
        block_corner_cutting: The diagonal rule stored in the map.

    Returns:
        The room; every free tile is reachable from the start, facing east.

    Raises:
        ValueError: an argument out of range ("expected X, got Y").
    """
    gen = _as_rng(rng)
    settings = _check_settings(height, width, partitions, furniture_density, furniture_size,
                               door_width, min_room_size)
    h, w = _draw(gen, settings["height"]), _draw(gen, settings["width"])
    obstacles = np.zeros((h, w), dtype=bool)
    _split_walls(obstacles, gen, _draw(gen, settings["partitions"]), settings["min_room_size"],
                 settings["door_width"])
    _connect(obstacles, gen)
    density = settings["furniture_density"]
    if isinstance(density, tuple):  # drawn only for a range: a fixed density keeps its rooms
        density = float(gen.uniform(*density))
    _furnish(obstacles, gen, density, settings["furniture_size"])
    free = np.argwhere(~obstacles)
    start = free[int(gen.integers(len(free)))] if random_start else free[0]
    return GridMap(obstacles, (int(start[0]), int(start[1])), 0, name or f"generated{h}x{w}",
                   bool(block_corner_cutting))


@dataclass
class RoomGenerator:
    """A configured :func:`generate_room`, callable with a generator or seed.

    Meant for Hydra, e.g. ``_target_: components.env.maps.generator.RoomGenerator`` with
    ``height: [8, 20]``; lists are turned into ``(min, max)`` pairs. The fields are the
    keyword arguments of :func:`generate_room` and are checked on construction.
    """

    height: IntRange = (8, 20)
    width: IntRange = (8, 20)
    partitions: IntRange = 0
    furniture_density: float | tuple[float, float] = 0.1
    furniture_size: IntRange = (1, 3)
    door_width: int = 2
    min_room_size: int = 3
    random_start: bool = True
    name: str | None = None
    block_corner_cutting: bool = False

    def __post_init__(self) -> None:
        settings = _check_settings(self.height, self.width, self.partitions, self.furniture_density,
                                   self.furniture_size, self.door_width, self.min_room_size)
        for key, value in settings.items():
            setattr(self, key, value)

    def kwargs(self) -> dict[str, Any]:
        """The settings as keyword arguments of :func:`generate_room`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def __call__(self, rng: np.random.Generator | int) -> GridMap:
        """A new room drawn from ``rng`` (a generator or a seed)."""
        return generate_room(rng, **self.kwargs())
