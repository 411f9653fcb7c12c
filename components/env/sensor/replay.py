"""What the robot knew along a path, for pictures: the known map after each state, and the footprint.

A path (``(row, col, heading)`` states, start first, as ``results.json`` and the runner
keep it) holds everything the sensor saw: each state's heading is the action that led to
it, and the known map depends only on the poses stood on and the moves bumped
(``docs/sensor.md``). :func:`known_along_path` replays the path in a one-row
``CleaningEnv`` with the sensor and returns the known map after every state;
:func:`footprint_outline` gives the edges around the tiles the sensor reaches from a pose,
which the GIF, the PNG and the live window draw.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from components.env.maps.grid_map import GridMap
from components.env.sensor.rays import footprint

#: An edge between tile corners: ``((x0, y0), (x1, y1))`` with ``x`` the column and ``y`` the row of
#: the corner (a tile ``(r, c)`` spans ``x`` in ``c..c+1``, ``y`` in ``r..r+1``).
Edge = tuple[tuple[int, int], tuple[int, int]]


def known_along_path(gmap: GridMap, path: Sequence[Sequence[int]], radius: int,
                     metric: str = "lidar") -> np.ndarray:
    """int8 ``[len(path), H, W]``: the env's ``"known"`` map after each state of ``path``.

    Args:
        gmap: the room (its diagonal rule is the env's).
        path: ``(row, col, heading)`` states, start first.
        radius, metric: the sensor (``CleaningEnv``'s ``sensor_radius``, ``sensor_metric``).

    Raises:
        ValueError: an empty path, or one the env's rules do not play on ``gmap`` (a move
            that was blocked, a jump).
    """
    from components.env.env import CleaningEnv  # the env imports this package

    states = np.asarray(path, dtype=np.int64).reshape(-1, 3)
    if len(states) == 0:
        raise ValueError("path: expected at least the start state, got an empty path")
    start = GridMap(gmap.obstacles, (int(states[0, 0]), int(states[0, 1])), int(states[0, 2]), gmap.name,
                    gmap.block_corner_cutting)
    env = CleaningEnv(start, 1, max_steps=len(states) + 1, sensor_radius=radius, sensor_metric=metric,
                      block_corner_cutting=gmap.block_corner_cutting)
    import torch

    td = env.reset()
    out = np.empty((len(states), *gmap.shape), dtype=np.int8)
    out[0] = td["known"][0].numpy()
    for k in range(1, len(states)):
        td["action"] = torch.tensor([int(states[k, 2])])
        td = env.step(td).pop("next")
        pos = tuple(int(v) for v in td["position"][0])
        if pos != (int(states[k, 0]), int(states[k, 1])):
            raise ValueError(f"path[{k}] = {tuple(states[k].tolist())}: expected the env's move from "
                             f"{tuple(states[k - 1].tolist())} to reach it, got {pos}")
        out[k] = td["known"][0].numpy()
    return out


def footprint_outline(position: tuple[int, int], radius: int, metric: str, shape: tuple[int, int]) -> list[Edge]:
    """The outer edges of the footprint's tiles around ``position``, cut to a map of ``shape``."""
    h, w = shape
    inside = np.zeros((h + 2, w + 2), dtype=bool)
    for dr, dc in footprint(radius, metric):
        r, c = position[0] + int(dr), position[1] + int(dc)
        if 0 <= r < h and 0 <= c < w:
            inside[r + 1, c + 1] = True
    edges: list[Edge] = []
    for r, c in np.argwhere(inside[1:-1, 1:-1]):
        if not inside[r, c + 1]:  # the tile above
            edges.append(((c, r), (c + 1, r)))
        if not inside[r + 2, c + 1]:
            edges.append(((c, r + 1), (c + 1, r + 1)))
        if not inside[r + 1, c]:
            edges.append(((c, r), (c, r + 1)))
        if not inside[r + 1, c + 2]:
            edges.append(((c + 1, r), (c + 1, r + 1)))
    return edges
