"""MovingAI benchmark maps (``.map``), as in https://movingai.com/benchmarks/formats.html.

The file starts with a header, then the rows::

    type octile
    height 3
    width 4
    map
    ..@.
    .T..
    ....

``.`` and ``G`` (ground) and ``S`` (swamp) are free; ``@`` ``O`` (out of bounds), ``T``
(trees) and ``W`` (water) are blocked. The format has no start: the robot starts on the
first free tile in reading order of the largest connected part of the floor, facing east,
unless a start is given.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from components.env.maps.errors import MapError, MapFormatError
from components.env.maps.grid_map import GridMap
from components.env.maps.text_format import describe_char, first_free_tile, is_decimal, read_file_text, split_lines

FREE_CHARS: str = ".GS"
BLOCKED_CHARS: str = "@OTW"
_HEADER_KEYS: tuple[str, ...] = ("type", "height", "width")


def _allowed() -> str:
    return ", ".join(repr(c) for c in FREE_CHARS + BLOCKED_CHARS)


def _parse_header(lines: list[str], source: str) -> tuple[int, int, int]:
    """Read the header up to the ``map`` line.

    Returns:
        ``(height, width, index of the first row line)``.
    """
    values: dict[str, int] = {}
    for index, raw in enumerate(lines):
        lineno, line = index + 1, raw.strip()
        if not line:
            continue
        parts = line.split(None, 1)
        key, value = parts[0].lower(), (parts[1] if len(parts) > 1 else "")
        column = len(raw) - len(raw.lstrip()) + 1
        after_key = raw[column - 1 + len(key):]
        value_col = column + len(key) + len(after_key) - len(after_key.lstrip())
        if key == "map" and not value:
            missing = [k for k in _HEADER_KEYS if k not in values]
            if missing:
                raise MapFormatError(f"expected a {' and '.join(repr(k) for k in missing)} line before "
                                     "'map', got none", source, lineno, column)
            return values["height"], values["width"], index + 1
        if key not in _HEADER_KEYS:
            raise MapFormatError(f"expected a header line 'type', 'height', 'width' or 'map', got {line!r}",
                                 source, lineno, column)
        if key in values:
            raise MapFormatError(f"expected one {key!r} line, got a second one", source, lineno, column)
        if key == "type":
            if value != "octile":
                raise MapFormatError(f"expected map type 'octile', got {value!r}", source, lineno, value_col)
            values[key] = 0
        elif not (is_decimal(value) and int(value) >= 1):
            raise MapFormatError(f"expected {key} as an integer >= 1, got {value!r}",
                                 source, lineno, value_col)
        else:
            values[key] = int(value)
    raise MapFormatError("expected a 'map' line after the header, got end of file", source, len(lines) + 1, 1)


def _parse_rows(lines: list[str], first: int, height: int, width: int, source: str) -> np.ndarray:
    """Read ``height`` rows of ``width`` tiles starting at ``lines[first]``.

    The header is checked against the rows before anything of its size is allocated: a header
    of ``height 1000000 width 1000000`` over three short rows is an error, not 931 GiB.
    """
    if len(lines) - first < height:
        raise MapFormatError(f"expected {height} map rows (the header's height), got {len(lines) - first}",
                             source, len(lines) + 1, 1)
    rows = []  # grows with the rows read, never with what the header claims
    for r in range(height):
        index = first + r
        row = lines[index].rstrip(" \t\r")
        for c, char in enumerate(row[:width]):
            if char not in BLOCKED_CHARS and char not in FREE_CHARS:
                raise MapFormatError(f"unknown tile character {describe_char(char)}; expected one of {_allowed()}",
                                     source, index + 1, c + 1)
        if len(row) != width:
            raise MapFormatError(f"expected {width} tiles a row (the header's width), got {len(row)}",
                                 source, index + 1, min(len(row), width) + 1)
        rows.append(np.frombuffer(row.encode("latin-1", "replace"), dtype=np.uint8))
    blocked = np.frombuffer(BLOCKED_CHARS.encode("latin-1"), dtype=np.uint8)
    obstacles = np.isin(np.stack(rows), blocked)
    for index in range(first + height, len(lines)):
        if lines[index].strip():
            raise MapFormatError(f"expected end of file after {height} rows (the header's height), "
                                 "got another row", source, index + 1, 1)
    return obstacles


def parse_movingai(text: str, name: str = "map", source: str = "<string>",
                   start: tuple[int, int] | None = None, heading: int = 0) -> GridMap:
    """Parse the text of a MovingAI ``.map`` file.

    Args:
        text: The file contents.
        name: Name of the resulting map.
        source: What to call the text in error messages.
        start: ``(row, col)`` of the start; default the first free tile in reading order of the
            largest connected part (``default_start``).
        heading: Start heading, 0..7 (default east).

    Returns:
        The map.

    Raises:
        MapFormatError: a bad header, a wrong number or width of rows, an unknown
            character (with 1-based line and column), no free tile, or a bad start.
    """
    lines = split_lines(text)
    height, width, first = _parse_header(lines, source)
    obstacles = _parse_rows(lines, first, height, width, source)
    if first_free_tile(obstacles) is None:
        raise MapFormatError(f"expected at least one free tile ({', '.join(FREE_CHARS)}), got none",
                             source)
    try:
        return GridMap(obstacles, start, heading, name)
    except MapError as exc:
        raise MapFormatError(str(exc), source) from exc


def read_movingai(path: str | os.PathLike[str], start: tuple[int, int] | None = None,
                  heading: int = 0) -> GridMap:
    """Read a MovingAI ``.map`` file; the map is named after the file's stem.

    Args:
        path: The ``.map`` file.
        start: ``(row, col)`` of the start; default the first free tile in reading order of the
            largest connected part (``default_start``).
        heading: Start heading, 0..7 (default east).

    Raises:
        MapFormatError: the file is missing or does not parse (see :func:`parse_movingai`).
    """
    return parse_movingai(read_file_text(path), Path(path).stem, str(path), start, heading)
