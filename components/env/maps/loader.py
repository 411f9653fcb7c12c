"""One entry point for every map source: a built-in room name or a map file."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path

from components.env.maps.errors import MapError
from components.env.maps.grid_map import GridMap
from components.env.maps.movingai import read_movingai
from components.env.maps.rooms import BUILTIN_ROOMS, load_room
from components.env.maps.rosmap import read_rosmap
from components.env.maps.text_format import read_text

logger = logging.getLogger(__name__)

#: File readers by (lower-case) extension.
READERS: dict[str, Callable[[Path], GridMap]] = {
    ".txt": read_text,
    ".room": read_text,
    ".map": read_movingai,
    ".yaml": read_rosmap,
    ".yml": read_rosmap,
}


def unreachable_warning(gmap: GridMap, source: str | None = None) -> str | None:
    """The warning for free tiles ``gmap``'s start cannot reach (None when it reaches them all).

    It names the map's own start, so call it once the start is final (after ``with_start``).
    """
    lost = gmap.free_tiles - gmap.reachable_tiles
    if not lost:
        return None
    where = f" ({source})" if source else ""
    return (f"map {gmap.name}{where}: {lost} of {gmap.free_tiles} free tiles cannot be reached from the start "
            f"{gmap.start}; they are left out of coverage (it counts the {gmap.reachable_tiles} "
            f"tile{'s' if gmap.reachable_tiles != 1 else ''} the start reaches, {100 * gmap.reachable_share:.1f}% "
            "of the free floor)")


def load_map(spec: str | os.PathLike[str], start: tuple[int, int] | None = None) -> GridMap:
    """A map from a built-in room name or a file path, the format chosen by extension.

    ``.txt``/``.room`` is the project's text format, ``.map`` MovingAI and
    ``.yaml``/``.yml`` a ROS occupancy grid. Free tiles the start cannot reach are
    logged as a warning (they stay in :attr:`GridMap.unreachable` and are left out of
    coverage).

    Args:
        spec: A name from :data:`~components.env.maps.rooms.BUILTIN_ROOMS` or a path.
        start: ``(row, col)`` of the start instead of the map's own (its heading kept); the
            reachable tiles and the warning follow it.

    Returns:
        The map.

    Raises:
        MapError: neither a built-in name nor an existing file, or an unsupported extension;
            :class:`~components.env.maps.errors.MapFormatError` for a file that does not parse;
            :class:`~components.env.maps.errors.StartError` for a ``start`` outside the map or on
            an obstacle.
    """
    if not isinstance(spec, (str, os.PathLike)):
        raise MapError(f"expected a room name or a map file path, got {spec!r}")
    if isinstance(spec, str) and spec in BUILTIN_ROOMS:
        return _with_start(load_room(spec), start, None)
    path = Path(spec)
    extensions = ", ".join(READERS)
    if not path.is_file():
        raise MapError(f"unknown map {str(spec)!r}: expected a built-in room (one of: "
                       f"{', '.join(BUILTIN_ROOMS)}) or an existing file ({extensions}), got neither")
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise MapError(f"map file {str(path)!r}: expected an extension one of {extensions}, "
                       f"got {path.suffix or 'none'!r}")
    return _with_start(reader(path), start, str(path))


def _with_start(gmap: GridMap, start: tuple[int, int] | None, source: str | None) -> GridMap:
    if start is not None:
        gmap = gmap.with_start(start)
    warning = unreachable_warning(gmap, source)
    if warning is not None:
        logger.warning(warning)
    return gmap
