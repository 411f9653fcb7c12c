"""The automatic episode cap of an evaluation: long enough for the room at hand."""

from __future__ import annotations

from components.env.maps.grid_map import GridMap

#: Default steps a reachable tile (``eval.max_steps_per_tile``).
STEPS_PER_TILE = 50
#: Default floor of the cap (``env.max_steps``).
MIN_STEPS = 500


def auto_max_steps(gmap: GridMap, min_steps: int = MIN_STEPS, per_tile: int = STEPS_PER_TILE) -> int:
    """``max(min_steps, per_tile * reachable tiles)``: large rooms are not cut short.

    Raises:
        ValueError: ``min_steps`` or ``per_tile`` is not a positive integer.
    """
    for key, value in (("min_steps", min_steps), ("per_tile", per_tile)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{key}: expected a positive integer, got {value!r}")
    return max(min_steps, per_tile * gmap.reachable_tiles)
