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
up) for a robot to follow (:mod:`components.env.maps.frame`). PGM images (``P5`` binary
and ``P2`` text) are read here; other formats need Pillow.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from components.env.constants import TILE_SIZE_M
from components.env.maps.errors import MapError, MapFormatError
from components.env.maps.frame import MapFrame
from components.env.maps.grid_map import GridMap
from components.env.maps.text_format import first_free_tile, read_file_text

_REQUIRED_KEYS: tuple[str, ...] = ("image", "resolution")
_OPTIONAL_KEYS: dict[str, Any] = {"origin": [0.0, 0.0, 0.0], "negate": 0, "occupied_thresh": 0.65,
                                  "free_thresh": 0.196, "mode": "trinary"}
_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
_EPS = 1e-6


def _line_col(data: bytes, offset: int) -> tuple[int, int]:
    """1-based line and column of byte ``offset`` in ``data``."""
    line = data.count(b"\n", 0, offset) + 1
    return line, offset - (data.rfind(b"\n", 0, offset) + 1) + 1


def _next_token(data: bytes, pos: int) -> tuple[bytes, int, int]:
    """The next whitespace-separated PGM token at or after ``pos``, skipping ``#`` comments.

    Returns:
        ``(token, start offset, end offset)``; the token is empty at end of data.
    """
    n = len(data)
    while pos < n:
        if data[pos] == ord("#"):
            end = data.find(b"\n", pos)
            pos = n if end < 0 else end + 1
        elif data[pos : pos + 1].isspace():
            pos += 1
        else:
            break
    start = pos
    while pos < n and not data[pos : pos + 1].isspace() and data[pos] != ord("#"):
        pos += 1
    return data[start:pos], start, pos


def _header_int(data: bytes, pos: int, what: str, low: int, high: int, source: str) -> tuple[int, int]:
    token, start, end = _next_token(data, pos)
    if not token.isdigit() or not low <= int(token) <= high:
        got = repr(token.decode("latin-1")) if token else "end of file"
        raise MapFormatError(f"bad PGM header: expected {what} as an integer in {low}..{high}, got {got}",
                             source, *_line_col(data, start))
    return int(token), end


def parse_pgm(data: bytes, source: str = "<bytes>") -> np.ndarray:
    """Decode a PGM image (``P5`` binary or ``P2`` text).

    Args:
        data: The file's bytes.
        source: What to call the data in error messages.

    Returns:
        uint8 ``[H, W]`` grey values scaled to 0..255, row 0 the top of the image.

    Raises:
        MapFormatError: a bad magic number, header value or raster, with its line and column.
    """
    magic = data[:2]
    if magic not in (b"P5", b"P2"):
        raise MapFormatError(f"expected a PGM image starting with 'P5' or 'P2', got {magic!r}", source, 1, 1)
    width, pos = _header_int(data, 2, "the width", 1, 1 << 24, source)
    height, pos = _header_int(data, pos, "the height", 1, 1 << 24, source)
    maxval, pos = _header_int(data, pos, "the maximum grey value", 1, 65535, source)
    count = width * height
    if magic == b"P5":
        size = 1 if maxval < 256 else 2
        raster = data[pos + 1:]
        if raster[count * size:] in (b"\n", b"\r\n"):  # a line end some writers add after the raster
            raster = raster[:count * size]
        if len(raster) < count * size:
            raise MapFormatError(f"truncated PGM raster: expected {count * size} bytes for {width}x{height} "
                                 f"pixels, got {len(raster)}", source)
        if len(raster) > count * size:
            raise MapFormatError(_size_mismatch(width, height, size, len(raster)), source)
        values = np.frombuffer(raster, dtype=np.uint8 if size == 1 else ">u2").astype(np.int64)
    else:
        values = _parse_p2_raster(data, pos, count, maxval, source)
    if int(values.max(initial=0)) > maxval:
        raise MapFormatError(f"expected pixel values <= {maxval} (the header's maximum), got "
                             f"{int(values.max())}", source)
    scaled = values if maxval == 255 else np.rint(values * (255.0 / maxval))
    return scaled.astype(np.uint8).reshape(height, width)


def _size_mismatch(width: int, height: int, size: int, got: int) -> str:
    """The error for a binary raster longer than its header says, naming both sizes."""
    found = f"{got} bytes"
    if got % (width * size) == 0:
        found += f", {width}x{got // (width * size)} pixels at the header's width"
    return (f"PGM raster size differs from its header: the header says {width}x{height} pixels "
            f"({width * height * size} bytes), the file holds {found}")


def _parse_p2_raster(data: bytes, pos: int, count: int, maxval: int, source: str) -> np.ndarray:
    """The ``count`` text pixel values of a ``P2`` image after header offset ``pos``."""
    tokens = re.sub(rb"#[^\n]*", b"", data[pos:]).split()
    if len(tokens) == count and all(t.isdigit() for t in tokens):
        values = np.array([int(t) for t in tokens], dtype=np.int64)
        if int(values.max(initial=0)) <= maxval:
            return values
    for index in range(count + 1):  # slow path: find the bad token and where it is
        token, start, pos = _next_token(data, pos)
        if index == count:
            if token:
                raise MapFormatError(f"PGM raster size differs from its header: expected {count} pixel values "
                                     f"(the header's size), got more: {len(tokens)}",
                                     source, *_line_col(data, start))
            break
        if not token:
            raise MapFormatError(f"truncated PGM raster: expected {count} pixel values, got {index}",
                                 source, *_line_col(data, start))
        if not token.isdigit() or int(token) > maxval:
            raise MapFormatError(f"expected a pixel value in 0..{maxval}, got {token.decode('latin-1')!r}",
                                 source, *_line_col(data, start))
    raise MapFormatError("unreadable PGM raster", source)  # pragma: no cover - the checks above cover it


def read_image(path: Path) -> np.ndarray:
    """Grey values uint8 ``[H, W]`` of a PGM (read here) or any image Pillow reads."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MapFormatError(f"expected an existing, readable image file, got {exc.strerror or exc}",
                             str(path)) from exc
    if data[:2] in (b"P5", b"P2") or path.suffix.lower() == ".pgm":
        return parse_pgm(data, str(path))
    try:
        from PIL import Image  # only needed for non-PGM images

        with Image.open(path) as image:
            return np.asarray(image.convert("L"), dtype=np.uint8)
    except OSError as exc:
        raise MapFormatError(f"expected an image Pillow can read, got: {exc}", str(path)) from exc


def _key_marks(text: str) -> dict[str, tuple[int, int]]:
    """1-based line and column of every top-level key of a YAML mapping."""
    node = yaml.compose(text, Loader=yaml.SafeLoader)
    if not isinstance(node, yaml.MappingNode):
        return {}
    return {str(k.value): (k.start_mark.line + 1, k.start_mark.column + 1) for k, _ in node.value}


def _number(config: dict[str, Any], key: str, marks: dict[str, tuple[int, int]], source: str,
            low: float, high: float, low_open: bool = False) -> float:
    value = config[key]
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    ok = ok and (low < value if low_open else low <= value) and value <= high
    if not ok:
        bound = f"> {low}" if high == math.inf else f"in {'(' if low_open else '['}{low}, {high}]"
        raise MapFormatError(f"expected {key} as a number {bound}, got {value!r}{_text_hint(value)}",
                             source, *marks.get(key, (None, None)))
    return float(value)


def _text_hint(value: object) -> str:
    """Why a number reads as text: YAML 1.1 takes ``1e-9`` (no ``.`` before the exponent) as a string."""
    try:
        number = float(value) if isinstance(value, str) else None
    except ValueError:
        number = None
    if number is None:
        return ""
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
        config = yaml.safe_load(text)
        marks = _key_marks(text)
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


def _tile_ranges(n_pixels: int, resolution: float, tile_size_m: float) -> list[tuple[int, int, bool]]:
    """For each tile along one axis: first pixel, end pixel and whether it lies inside the image."""
    extent = n_pixels * resolution
    n_tiles = max(1, math.ceil(extent / tile_size_m - _EPS))
    ranges = []
    for i in range(n_tiles):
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
    free = _free_pixels(read_image(image_path), config, marks, source)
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
