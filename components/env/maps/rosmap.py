"""ROS ``map_server`` occupancy grids (YAML + image), resampled to 0.5 m tiles.

The YAML file names the image (relative to the YAML file) and how to read it::

    image: office.pgm
    resolution: 0.05          # metres a pixel
    origin: [-10.0, -10.0, 0.0]
    negate: 0
    occupied_thresh: 0.65
    free_thresh: 0.196
    mode: trinary             # optional: trinary (default), scale or raw

A pixel's occupancy is ``p = (255 - v) / 255`` (``v / 255`` with ``negate``); it is free
if ``p < free_thresh``, occupied if ``p > occupied_thresh`` and unknown otherwise. In
``raw`` mode the value is the occupancy in percent and only ``0`` is free. A tile is
free only if every pixel it overlaps is free (SPEC section 9); the map covers
``ceil(size * resolution / tile)`` tiles, and the part of a border tile outside the
image counts as unknown, so such a tile is an obstacle. Row 0 is the top of the image.
The tiles ignore ``origin``; :func:`ros_frame` places them in the map's frame (metres, ``y``
up) for a robot to follow (:mod:`components.env.maps.frame`). Images are read by
:mod:`components.env.maps.images` (PGM there, other formats through Pillow).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from components.env.constants import TILE_SIZE_M
from components.env.memory import available_memory_bytes, gib
from components.env.maps.errors import MapError, MapFormatError
from components.env.maps.frame import MapFrame
from components.env.maps.grid_map import GridMap
from components.env.maps.images import read_image
from components.env.maps.text_format import first_free_tile, read_file_text

_REQUIRED_KEYS: tuple[str, ...] = ("image", "resolution")
_OPTIONAL_KEYS: dict[str, Any] = {"origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
                                  "free_thresh": 0.196, "mode": "trinary"}
_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
_EPS = 1e-6
#: Most tiles a ROS map may cut into (16384 x 16384, 8 km a side at 0.5 m): past it the resolution
#: is almost surely wrong (a 2x2 image at 10000 m a pixel is 40000 x 40000 tiles).
MAX_TILES = 2**28
#: Bytes a tile costs while a map loads (its obstacles, the pixel pass, reachability's labels and queue).
LOAD_BYTES_PER_TILE = 24


class _Marks(dict):
    """1-based ``(line, column)`` of every top-level key; ``quoted``: keys whose value is quoted."""

    quoted: frozenset[str] = frozenset()


def _key_marks(text: str, source: str) -> _Marks:
    """Where every top-level key of a YAML mapping is, which values are quoted; a key given twice is
    refused (YAML keeps the last value silently)."""
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    marks = _Marks()
    if not isinstance(node, yaml.MappingNode):
        return marks
    quoted = set()
    for key, value in node.value:
        name, where = str(key.value), (key.start_mark.line + 1, key.start_mark.column + 1)
        if name in marks:
            raise MapFormatError(f"duplicate key {name!r} (first on line {marks[name][0]}); expected each key "
                                 "once (YAML would keep the last value)", source, *where)
        marks[name] = where
        if isinstance(value, yaml.ScalarNode) and value.style in ("'", '"'):
            quoted.add(name)
    marks.quoted = frozenset(quoted)
    return marks


def _number(config: dict[str, Any], key: str, marks: dict[str, tuple[int, int]], source: str,
            low: float, high: float, low_open: bool = False) -> float:
    value = config[key]
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (low < value if low_open else low <= value) and value <= high
    if not ok:
        bound = f"> {low}" if high == math.inf else f"in {'(' if low_open else '['}{low}, {high}]"
        hint = _text_hint(key, value, key in getattr(marks, "quoted", ()))
        raise MapFormatError(f"expected {key} as a number {bound}, got {value!r}{hint}",
                             source, *marks.get(key, (None, None)))
    return float(value)


def _text_hint(key: str, value: object, quoted: bool) -> str:
    """Why a number reads as text: quotes, or YAML 1.1's ``1e-9`` (no ``.`` before the exponent)."""
    try:
        number = float(value) if isinstance(value, str) else None
    except ValueError:
        number = None
    if number is None:
        return ""
    if quoted:
        return f", a quoted string (write {key}: {value.strip()} without the quotes: YAML reads a quoted value as text)"
    return f", which YAML reads as text (write {number:.1e}: a '.' before the exponent makes it a number)"


def _check_origin(config: dict[str, Any], marks: dict[str, tuple[int, int]], source: str) -> None:
    """The tiles start at the image's top-left whatever the origin (:func:`ros_frame` uses it), but it
    must be well formed."""
    origin = config["origin"]
    numbers = isinstance(origin, (list, tuple)) and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in origin)
    if not (numbers and len(origin) in (2, 3)):
        raise MapFormatError(f"expected origin as [x, y, yaw] numbers, got {origin!r}",
                             source, *marks.get("origin", (None, None)))


def _read_config(yaml_path: Path) -> tuple[dict[str, Any], dict[str, tuple[int, int]]]:
    """The YAML settings (defaults filled in) and where each key is."""
    source, text = str(yaml_path), read_file_text(yaml_path)
    try:
        marks = _key_marks(text, source)
        config = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = (mark.line + 1, mark.column + 1) if mark is not None else (None, None)
        raise MapFormatError(f"expected valid YAML, got: {getattr(exc, 'problem', None) or exc}",
                             source, *where) from exc
    if not isinstance(config, dict):
        raise MapFormatError(f"expected a YAML mapping of map settings, got {type(config).__name__}", source)
    allowed = (*_REQUIRED_KEYS, *_OPTIONAL_KEYS)
    for key in config:
        if key not in allowed:
            raise MapFormatError(f"unknown key {key!r}; expected one of: {', '.join(allowed)}",
                                 source, *marks.get(str(key), (None, None)))
    for key in _REQUIRED_KEYS:
        if key not in config:
            raise MapFormatError(f"expected the key {key!r}, got none", source)
    config = {**_OPTIONAL_KEYS, **config}
    _check_origin(config, marks, source)
    return config, marks


def _free_pixels(grey: np.ndarray, config: dict[str, Any], marks: dict[str, tuple[int, int]],
                 source: str) -> np.ndarray:
    """bool ``[H, W]``: True where a pixel is free by the YAML settings."""
    mode = config["mode"]
    if mode not in _MODES:
        raise MapFormatError(f"expected mode one of: {', '.join(_MODES)}, got {mode!r}",
                             source, *marks.get("mode", (None, None)))
    if config["negate"] not in (0, 1):  # True/False compare equal to 1/0
        raise MapFormatError(f"expected negate 0 or 1, got {config['negate']!r}",
                             source, *marks.get("negate", (None, None)))
    if mode == "raw":
        return grey == 0
    free_thresh = _number(config, "free_thresh", marks, source, 0.0, 1.0)
    occupied_thresh = _number(config, "occupied_thresh", marks, source, 0.0, 1.0)
    if free_thresh > occupied_thresh:
        raise MapFormatError(f"expected free_thresh <= occupied_thresh ({occupied_thresh}), "
                             f"got {free_thresh}",
                             source, *marks.get("free_thresh", (None, None)))
    value = grey.astype(np.float64)
    occupancy = value / 255.0 if config["negate"] else (255.0 - value) / 255.0
    return occupancy < free_thresh


def _tile_count(n_pixels: int, resolution: float, tile_size_m: float) -> int:
    """Tiles along one axis of ``n_pixels`` pixels (a partial tile at the edge counts)."""
    return max(1, math.ceil(n_pixels * resolution / tile_size_m - _EPS))


def _check_size(shape: tuple[int, int], resolution: float, tile_size_m: float, marks: dict[str, tuple[int, int]],
                source: str) -> None:
    """Refuse, before any tile exists, a map past :data:`MAX_TILES` or past the memory free here."""
    rows, cols = (_tile_count(n, resolution, tile_size_m) for n in shape)
    tiles, free = rows * cols, available_memory_bytes()
    need = tiles * LOAD_BYTES_PER_TILE
    if tiles <= MAX_TILES and (free is None or need <= free):
        return
    limit = f"more than the {MAX_TILES} tiles a map may have" if tiles > MAX_TILES else \
        f"more than the {gib(free)} free here"
    raise MapFormatError(f"resolution {resolution:g} m a pixel makes the {shape[1]}x{shape[0]}-pixel image "
                         f"{rows}x{cols} tiles of {tile_size_m:g} m ({tiles:.3g} tiles, about {gib(need)} to load), "
                         f"{limit}; expected the image's metres a pixel (ROS maps use about 0.01 to 0.1)",
                         source, *marks.get("resolution", (None, None)))


def _tile_ranges(n_pixels: int, resolution: float, tile_size_m: float) -> list[tuple[int, int, bool]]:
    """For each tile along one axis: first pixel, end pixel and whether it lies inside the image."""
    ranges = []
    for i in range(_tile_count(n_pixels, resolution, tile_size_m)):
        lo, hi = i * tile_size_m / resolution, (i + 1) * tile_size_m / resolution
        first, end = math.floor(lo + _EPS), math.ceil(hi - _EPS)
        ranges.append((first, min(end, n_pixels), end <= n_pixels))
    return ranges


def resample_free(free: np.ndarray, resolution: float, tile_size_m: float = TILE_SIZE_M) -> np.ndarray:
    """Tile obstacles from pixel freedom: a tile is free only if every pixel in it is free.

    Args:
        free: bool ``[H, W]`` pixels, True where free.
        resolution: metres a pixel.
        tile_size_m: metres a tile.

    Returns:
        bool ``[ceil(H * res / tile), ceil(W * res / tile)]``, True for an obstacle tile;
        a tile reaching past the image's edge is an obstacle.
    """
    rows = _tile_ranges(free.shape[0], resolution, tile_size_m)
    cols = _tile_ranges(free.shape[1], resolution, tile_size_m)
    by_rows = np.array([free[a:b].all(axis=0) & inside for a, b, inside in rows], dtype=bool)
    by_tiles = np.array([by_rows[:, a:b].all(axis=1) & inside for a, b, inside in cols], dtype=bool).T
    return ~by_tiles


def _open_map(yaml_path: Path, tile_size_m: object) -> tuple[dict[str, Any], dict[str, tuple[int, int]], float, Path]:
    """A ROS map's checked YAML, its key marks, its resolution and its image's path.

    Raises:
        ValueError: ``tile_size_m`` is not a positive number.
        MapFormatError: bad YAML, a bad resolution, or an image name that names no file.
    """
    if isinstance(tile_size_m, bool) or not isinstance(tile_size_m, (int, float)) or not tile_size_m > 0:
        raise ValueError(f"expected tile_size_m as a number > 0, got {tile_size_m!r}")
    source = str(yaml_path)
    config, marks = _read_config(yaml_path)
    resolution = _number(config, "resolution", marks, source, 0.0, math.inf, low_open=True)
    if not isinstance(config["image"], str) or not config["image"]:
        raise MapFormatError(f"expected image as a file name, got {config['image']!r}",
                             source, *marks.get("image", (None, None)))
    image_path = yaml_path.parent / config["image"]
    if not image_path.is_file():
        raise MapFormatError(f"expected the image file {str(image_path)!r} to exist, got no such file",
                             source, *marks.get("image", (None, None)))
    return config, marks, resolution, image_path


def read_rosmap(yaml_path: str | os.PathLike[str], tile_size_m: float = TILE_SIZE_M,
                start: tuple[int, int] | None = None, heading: int = 0) -> GridMap:
    """Read a ROS ``map_server`` map (YAML + image) as 0.5 m tiles.

    Args:
        yaml_path: The YAML file; its ``image`` is relative to the YAML's folder.
        tile_size_m: Tile size in metres (the SPEC's 0.5 m by default).
        start: ``(row, col)`` tile of the start; default the first free tile in reading order of the
            largest connected part (``default_start``).
        heading: Start heading, 0..7 (default east).

    Returns:
        The map, named after the YAML file's stem; see :attr:`GridMap.unreachable` for
        free tiles the start cannot reach.

    Raises:
        ValueError: ``tile_size_m`` is not a positive number.
        MapFormatError: a missing file, bad YAML, an unknown or bad key, a bad image, or
            no free tile, naming the file (and line and column where there is one).
    """
    yaml_path = Path(yaml_path)
    source = str(yaml_path)
    config, marks, resolution, image_path = _open_map(yaml_path, tile_size_m)
    grey = read_image(image_path)
    _check_size(grey.shape, resolution, float(tile_size_m), marks, source)
    free = _free_pixels(grey, config, marks, source)
    obstacles = resample_free(free, resolution, float(tile_size_m))
    if first_free_tile(obstacles) is None:
        raise MapFormatError(f"expected at least one free {tile_size_m} m tile, got none "
                             f"({obstacles.shape[0]}x{obstacles.shape[1]} tiles)", source)
    try:
        return GridMap(obstacles, start, heading, yaml_path.stem)
    except MapError as exc:
        raise MapFormatError(str(exc), source) from exc


def ros_frame(yaml_path: str | os.PathLike[str], tile_size_m: float = TILE_SIZE_M) -> MapFrame:
    """The frame of a ROS map's tiles (as :func:`read_rosmap` cuts them): poses in metres.

    ``origin`` is the pose of the image's bottom-left corner, ``x`` runs along the image's
    columns and ``y`` up its rows (row 0 of the image is its top, ``H x resolution`` metres
    above the origin), and a non-zero yaw turns the map about the origin; see
    :mod:`components.env.maps.frame`.

    Raises:
        ValueError: ``tile_size_m`` is not a positive number.
        MapFormatError: what :func:`read_rosmap` refuses in the YAML or the image.
    """
    config, _, resolution, image_path = _open_map(Path(yaml_path), tile_size_m)
    height_px = read_image(image_path).shape[0]
    origin = [float(v) for v in config["origin"]]
    yaw = origin[2] if len(origin) == 3 else 0.0
    return MapFrame(origin_x=origin[0], origin_y=origin[1], yaw=yaw, top_m=height_px * resolution,
                    tile_size_m=float(tile_size_m))
