"""The project's own plain-text map format (SPEC section 9).

One character a tile: ``#`` obstacle, ``.`` free, ``R`` the start facing east, or one of
``>`` ``^`` ``<`` ``v`` for a start facing east, north, west or south. Blank lines and
lines starting with ``;`` are ignored, except a ``; heading=N`` line, which sets the start
heading to ``N`` (0..7); :func:`to_text` writes one for the diagonal headings, which have
no arrow, so that ``parse_text(to_text(m)) == m`` for every map. Example::

    ; a 3x4 room, start in the bottom-left corner facing north
    ....
    .##.
    ^...

A map without a start puts the robot, facing east, on the first free tile in reading order
(top row first, left to right) of the largest connected part of the free floor
(:func:`~components.env.maps.grid_map.default_start`). A UTF-8 byte order mark, as some
editors write, is skipped. Lines end at ``\n`` or ``\r\n`` only: a form feed or a Unicode
line separator (U+2028) inside a row is an unknown tile character, not a line break.
"""

from __future__ import annotations

import os
import re
import unicodedata
from pathlib import Path

import numpy as np

from components.env.maps.errors import MapError, MapFormatError
from components.env.maps.grid_map import GridMap

FREE_CHAR = "."
OBSTACLE_CHAR = "#"
#: Start characters and the heading each one means.
START_CHARS: dict[str, int] = {"R": 0, ">": 0, "^": 2, "<": 4, "v": 6}
#: Every character allowed in a map row.
ALLOWED_CHARS: tuple[str, ...] = (OBSTACLE_CHAR, FREE_CHAR, *START_CHARS)
#: The character :func:`to_text` writes for each heading with an arrow.
_HEADING_CHARS: dict[int, str] = {0: "R", 2: "^", 4: "<", 6: "v"}
_START_CODES = np.array([ord(c) for c in START_CHARS], dtype="<u4")
_HEADING_RE = re.compile(r"^;\s*heading\s*=\s*(?P<value>\S*)\s*$")
#: Trailing characters a row may carry (an editor's spaces, a Windows line end's ``\r``).
_TRAILING = " \t\r"


def split_lines(text: str) -> list[str]:
    """The lines of a map file, split at ``\n`` (a ``\r\n``'s ``\r`` left for the row to strip).

    Not ``str.splitlines``, which also breaks at a form feed, U+2028 and other separators:
    one row with such a character would read as two rows (and a ragged map).
    """
    lines = text.split("\n")
    if lines[-1] == "":  # the file's last line end starts no line
        lines.pop()
    return lines


def describe_char(char: str) -> str:
    """``char`` for an error message: its ``repr``, and its Unicode name when it does not print."""
    if char.isprintable():
        return repr(char)
    return f"{char!r} ({unicodedata.name(char, 'a control character')})"


def is_decimal(value: str) -> bool:
    """Whether ``value`` is a non-empty run of ASCII digits (``str.isdigit`` also takes ``²``, which
    ``int`` refuses)."""
    return value.isascii() and value.isdigit()


def _allowed_list() -> str:
    return ", ".join(repr(c) for c in ALLOWED_CHARS)


def read_file_text(path: str | os.PathLike[str]) -> str:
    """The UTF-8 text of a map file (a leading BOM dropped), with read problems raised as
    :class:`MapFormatError`.

    Args:
        path: The file to read.

    Returns:
        The file's contents.

    Raises:
        MapFormatError: the file is missing, unreadable or not UTF-8 text.
    """
    try:
        return Path(path).read_text(encoding="utf-8-sig")  # -sig: a leading BOM is not a tile
    except FileNotFoundError as exc:
        raise MapFormatError("expected an existing map file, got no such file", str(path)) from exc
    except UnicodeDecodeError as exc:
        raise MapFormatError(f"expected UTF-8 text, got an undecodable byte at offset {exc.start}",
                             str(path)) from exc
    except OSError as exc:
        raise MapFormatError(f"expected a readable map file, got {exc.strerror or exc}", str(path)) from exc


def first_free_tile(obstacles: np.ndarray) -> tuple[int, int] | None:
    """The first free tile in reading order (top row first, left to right), or ``None``."""
    free = np.flatnonzero(~np.asarray(obstacles, dtype=bool))
    if free.size == 0:
        return None
    r, c = divmod(int(free[0]), int(obstacles.shape[1]))
    return (r, c)


def _parse_heading_comment(line: str, lineno: int, source: str) -> int | None:
    """The heading set by a ``; heading=N`` comment line, or ``None`` for another comment."""
    match = _HEADING_RE.match(line)
    if match is None:
        return None
    value = match.group("value")
    if not (is_decimal(value) and 0 <= int(value) <= 7):
        raise MapFormatError(f"expected a heading 0..7 after 'heading=', got {value!r}",
                             source, lineno, match.start("value") + 1)
    return int(value)


class _TextParser:
    """Collects rows, the start and the heading comment while lines are fed in order."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.rows: list[np.ndarray] = []
        self.width: int | None = None
        self.width_line = 0
        self.start: tuple[int, int, int, int, int] | None = None  # row, col, heading, line, column
        self.heading_comment: tuple[int, int] | None = None  # heading, line

    def feed(self, line: str, lineno: int) -> None:
        """Take one line of the file (without its line break)."""
        stripped = line.rstrip(_TRAILING)
        if not stripped:
            return
        if stripped.startswith(";"):
            self._comment(stripped, lineno)
            return
        if self.width is None:
            self.width, self.width_line = len(stripped), lineno
        row = len(self.rows)
        # One numpy pass a row (a Python loop a tile took 0.5 s a million tiles).
        codes = np.frombuffer(stripped.encode("utf-32-le"), dtype="<u4")
        obstacle = codes == ord(OBSTACLE_CHAR)
        is_start = np.isin(codes, _START_CODES)
        bad = np.flatnonzero(~(obstacle | is_start | (codes == ord(FREE_CHAR))))
        first_bad = int(bad[0]) if bad.size else len(codes)
        for col in np.flatnonzero(is_start[:first_bad]):  # in reading order, as a scan meets them
            self._set_start(row, int(col), START_CHARS[stripped[col]], lineno)
        if bad.size:
            raise MapFormatError(f"unknown tile character {describe_char(stripped[first_bad])}; expected one of "
                                 f"{_allowed_list()}", self.source, lineno, first_bad + 1)
        if len(codes) != self.width:
            raise MapFormatError(
                f"ragged row: expected {self.width} tiles (the width of the row on line "
                f"{self.width_line}), got {len(codes)}", self.source, lineno, min(len(codes), self.width) + 1)
        self.rows.append(obstacle)

    def _comment(self, line: str, lineno: int) -> None:
        heading = _parse_heading_comment(line, lineno, self.source)
        if heading is None:
            return
        if self.heading_comment is not None:
            raise MapFormatError(f"expected at most one '; heading=' line, got a second one "
                                 f"(the first is on line {self.heading_comment[1]})", self.source, lineno, 1)
        self.heading_comment = (heading, lineno)

    def _set_start(self, row: int, col: int, heading: int, lineno: int) -> None:
        if self.start is not None:
            raise MapFormatError(f"expected one start tile, got a second one (the first is at line "
                                 f"{self.start[3]}, column {self.start[4]})", self.source, lineno, col + 1)
        self.start = (row, col, heading, lineno, col + 1)

    def heading(self) -> int:
        """The start heading, from the start character and the heading comment."""
        char_heading = 0 if self.start is None else self.start[2]
        if self.heading_comment is None:
            return char_heading
        heading, lineno = self.heading_comment
        if self.start is not None and self.start[2] != 0 and heading != char_heading:
            raise MapFormatError(f"conflicting headings: the start arrow on line {self.start[3]} means "
                                 f"{char_heading}, expected the same in '; heading=', got {heading}",
                                 self.source, lineno, 1)
        return heading


def parse_text(text: str, name: str = "map", source: str = "<string>") -> GridMap:
    """Parse a map in the project's text format.

    Args:
        text: The file contents.
        name: Name of the resulting map.
        source: What to call the text in error messages (usually the file path).

    Returns:
        The map, with the start from the file or the default start facing east.

    Raises:
        MapFormatError: an unknown character, a ragged row, two starts, a bad or
            conflicting ``; heading=`` line, no rows, or no free tile; it names the
            source and, where there is one, the 1-based line and column.
    """
    parser = _TextParser(source)
    for lineno, line in enumerate(split_lines(text), start=1):
        parser.feed(line, lineno)
    if not parser.rows:
        raise MapFormatError("expected at least one map row, got none", source)
    obstacles = np.stack(parser.rows)
    heading = parser.heading()
    if parser.start is not None:
        start: tuple[int, int] | None = (parser.start[0], parser.start[1])
    else:
        start = None  # GridMap picks the default start
    if first_free_tile(obstacles) is None:
        raise MapFormatError(f"expected at least one free tile ({FREE_CHAR!r} or a start), got none", source)
    try:
        return GridMap(obstacles, start, heading, name)
    except MapError as exc:
        raise MapFormatError(str(exc), source) from exc


def read_text(path: str | os.PathLike[str]) -> GridMap:
    """Read a text-format map file; the map is named after the file's stem.

    Raises:
        MapFormatError: the file is missing, unreadable or does not parse.
    """
    return parse_text(read_file_text(path), name=Path(path).stem, source=str(path))


def to_text(gmap: GridMap) -> str:
    """The map in the text format, start included, so ``parse_text(to_text(m)) == m``.

    The start is written as ``R`` for heading 0 and as an arrow for north, west and
    south; a diagonal heading is written as ``R`` plus a ``; heading=N`` line.
    """
    chars = np.where(gmap.obstacles, OBSTACLE_CHAR, FREE_CHAR).astype("<U1")
    chars[gmap.start] = _HEADING_CHARS.get(gmap.heading, "R")
    name = " ".join(str(gmap.name).split())
    lines = [f"; map: {name} ({gmap.height}x{gmap.width})"]
    if gmap.heading not in _HEADING_CHARS:
        lines.append(f"; heading={gmap.heading}")
    lines.extend("".join(row) for row in chars)
    return "\n".join(lines) + "\n"


def write_text(gmap: GridMap, path: str | os.PathLike[str]) -> None:
    """Write ``gmap`` to ``path`` in the text format (UTF-8)."""
    Path(path).write_text(to_text(gmap), encoding="utf-8")
