"""Shared test helpers: hand-drawn maps."""

from __future__ import annotations

import components  # noqa: F401  (first: the OpenMP wait policy must be set before torch loads)
import numpy as np
import pytest

from components.env.maps.grid_map import GridMap


def draw(*rows: str, start: tuple[int, int] = (0, 0), heading: int = 0,
         block_corner_cutting: bool = False) -> GridMap:
    """A map from rows of ``#`` (obstacle) and ``.`` (free)."""
    obstacles = np.array([[ch == "#" for ch in row] for row in rows], dtype=bool)
    return GridMap(obstacles, start, heading, "drawn", block_corner_cutting)


@pytest.fixture
def drawn_map():
    return draw
