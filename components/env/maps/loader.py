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


def load_map(spec: str | os.PathLike[str]) -> GridMap:
    """A map from a built-in room name or a file path, the format chosen by extension.

    ``.txt``/``.room`` is the project's text format, ``.map`` MovingAI and
    ``.yaml``/``.yml`` a ROS occupancy grid. Free tiles the start cannot reach are
    logged as a warning (they stay in :attr:`GridMap.unreachable` and are left out of
    coverage).

    Args:
        spec: A name from :data:`~components.env.maps.rooms.BUILTIN_ROOMS` or a path.

    Returns:
        The map.

    Raises:
        MapError: neither a built-in name nor an existing file, or an unsupported
            extension; :class:`~components.env.maps.errors.MapFormatError` for a file
            that does not parse.
    """
    if not isinstance(spec, (str, os.PathLike)):
        raise MapError(f"expected a room name or a map file path, got {spec!r}")
    if isinstance(spec, str) and spec in BUILTIN_ROOMS:
        return load_room(spec)
    path = Path(spec)
    extensions = ", ".join(READERS)
    if not path.is_file():
        raise MapError(f"unknown map {str(spec)!r}: expected a built-in room (one of: "
                       f"{', '.join(BUILTIN_ROOMS)}) or an existing file ({extensions}), got neither")
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise MapError(f"map file {str(path)!r}: expected an extension one of {extensions}, "
                       f"got {path.suffix or 'none'!r}")
    gmap = reader(path)
    if gmap.unreachable:
        logger.warning("map %s (%s): %d of %d free tiles cannot be reached from the start %s; "
                       "they are left out of coverage", gmap.name, path, len(gmap.unreachable),
                       gmap.free_tiles, gmap.start)
    return gmap
