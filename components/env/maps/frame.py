"""A map's frame: where tile ``(row, col)`` lies in metres, and which way a heading points.

A robot follows poses, not tiles. :class:`MapFrame` turns a tile and a heading into a pose
``(x, y, theta)`` in a right-handed frame with ``y`` pointing up (north, towards row 0) and
``theta`` counter-clockwise from the ``x`` axis, as ROS uses:

- a ROS ``map_server`` map (:func:`~components.env.maps.rosmap.ros_frame`): the YAML's
  ``origin`` is the pose of the image's bottom-left corner (the lower-left corner of its
  bottom-left pixel; ROS flips image rows, row 0 of the image is its top), ``x`` along the
  image's columns, ``y`` up the image. A tile's pose is its centre: tile ``(row, col)``
  covers metres ``[col t, (col + 1) t]`` right of the image's left edge and
  ``[row t, (row + 1) t]`` below its top edge (``t`` the tile size, 0.5 m), so its centre is
  ``x = ox + (col + 0.5) t``, ``y = oy + H res - (row + 0.5) t`` (``H`` the image's height
  in pixels), rotated about the origin by the origin's yaw when it has one;
- any other map (:func:`grid_frame`: the text format, MovingAI, built-in rooms): the origin
  is the map's top-left corner, ``x`` east along the columns and ``y`` north, so
  ``x = (col + 0.5) t`` and ``y = -(row + 0.5) t`` (every ``y`` is negative).

Headings 0..7 are counter-clockwise from east (docs/rules.md), so heading ``h`` points at
``theta = h pi / 4`` (plus the origin's yaw), wrapped to ``(-pi, pi]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from components.env.constants import N_HEADINGS, TILE_SIZE_M


def _finite(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name}: expected a finite number, got {value!r}")
    return float(value)


@dataclass(frozen=True)
class MapFrame:
    """Tiles to poses in metres (see the module's docstring for the axes).

    Attributes:
        origin_x, origin_y: metres of the frame's reference corner (a ROS map's ``origin``;
            0 for the top-left corner of other maps).
        yaw: radians the map is turned by about that corner (a ROS origin's third number).
        top_m: how far the map's top edge lies above the reference corner, in metres (a ROS
            image's height ``H x resolution``; 0 when the corner is the top-left one).
        tile_size_m: metres a tile (0.5).
        frame_id: the frame's name in the files a robot reads (``map``).

    Raises:
        ValueError: a number that is not finite, or a tile size that is not > 0.
    """

    origin_x: float = 0.0
    origin_y: float = 0.0
    yaw: float = 0.0
    top_m: float = 0.0
    tile_size_m: float = TILE_SIZE_M
    frame_id: str = "map"

    def __post_init__(self) -> None:
        for name in ("origin_x", "origin_y", "yaw", "top_m", "tile_size_m"):
            object.__setattr__(self, name, _finite(getattr(self, name), name))
        if self.tile_size_m <= 0:
            raise ValueError(f"tile_size_m: expected a number > 0, got {self.tile_size_m!r}")

    def tile_centre(self, row: int, col: int) -> tuple[float, float]:
        """``(x, y)`` in metres of the centre of tile ``(row, col)``."""
        u = (col + 0.5) * self.tile_size_m
        v = self.top_m - (row + 0.5) * self.tile_size_m
        if self.yaw == 0.0:
            return self.origin_x + u, self.origin_y + v
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.origin_x + c * u - s * v, self.origin_y + s * u + c * v

    def theta(self, heading: int) -> float:
        """Radians in ``(-pi, pi]``, counter-clockwise from ``x``, of heading ``heading`` (0..7)."""
        if isinstance(heading, bool) or not 0 <= int(heading) < N_HEADINGS or int(heading) != heading:
            raise ValueError(f"heading: expected an integer in 0..{N_HEADINGS - 1}, got {heading!r}")
        angle = math.remainder(int(heading) * 2 * math.pi / N_HEADINGS + self.yaw, 2 * math.pi)
        return math.pi if angle <= -math.pi else angle

    def pose(self, row: int, col: int, heading: int) -> tuple[float, float, float]:
        """``(x, y, theta)`` of the robot on tile ``(row, col)`` facing ``heading``."""
        return (*self.tile_centre(row, col), self.theta(heading))


def grid_frame(tile_size_m: float = TILE_SIZE_M) -> MapFrame:
    """The frame of a map without one of its own: the top-left corner, ``x`` east, ``y`` north."""
    return MapFrame(tile_size_m=tile_size_m)
