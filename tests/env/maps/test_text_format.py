"""The project's text map format: parsing, errors with line and column, exact round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from components.env.maps.errors import MapError, MapFormatError
from components.env.maps.grid_map import GridMap
from components.env.maps.text_format import parse_text, read_text, to_text, write_text


def test_parses_non_square_map_with_arrow_start() -> None:
    gmap = parse_text("; a kitchen\n\n#....\n.#..<\n...#.\n", name="k")
    assert gmap.shape == (3, 5)
    assert gmap.name == "k"
    assert gmap.start == (1, 4)
    assert gmap.heading == 4
    expected = np.array([[1, 0, 0, 0, 0], [0, 1, 0, 0, 0], [0, 0, 0, 1, 0]], dtype=bool)
    np.testing.assert_array_equal(gmap.obstacles, expected)


@pytest.mark.parametrize(("char", "heading"), [("R", 0), (">", 0), ("^", 2), ("<", 4), ("v", 6)])
def test_start_characters_set_the_heading(char: str, heading: int) -> None:
    gmap = parse_text(f"...\n.{char}.\n")
    assert gmap.start == (1, 1)
    assert gmap.heading == heading


def test_no_start_means_first_free_tile_facing_east() -> None:
    gmap = parse_text("###\n##.\n...\n")
    assert gmap.start == (1, 2)
    assert gmap.heading == 0


def test_heading_comment_sets_a_diagonal_heading() -> None:
    assert parse_text("; heading=3\n.R\n..\n").heading == 3
    assert parse_text(";heading = 7\n..\n").heading == 7  # no start: first free tile
    assert parse_text("; heading=6\nv.\n").heading == 6  # agrees with the arrow


def test_trailing_whitespace_and_crlf_are_ignored() -> None:
    gmap = parse_text("..#  \r\nR..\r\n")
    assert gmap.shape == (2, 3)
    assert gmap.start == (1, 0)


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        ("; c\n...\n.x.\n", 3, 2, ["'x'", "'#', '.', 'R', '>', '^', '<', 'v'"]),
        ("...\n\n..\n", 3, 3, ["expected 3 tiles", "line 1", "got 2"]),
        ("...\n....\n", 2, 4, ["expected 3 tiles", "got 4"]),
        ("R..\n..^\n", 2, 3, ["one start", "line 1, column 1"]),
        ("; heading=8\n..\n", 1, 11, ["0..7", "'8'"]),
        ("; heading=x\n..\n", 1, 11, ["0..7", "'x'"]),
        ("; heading=1\n; heading=2\n..\n", 2, 1, ["at most one", "line 1"]),
        (";heading=1\n^.\n", 1, 1, ["conflicting", "got 1"]),
        ("..\n\t.\n", 2, 1, ["'\\t'"]),
    ],
)
def test_errors_name_line_and_column(text: str, line: int, column: int, words: list[str]) -> None:
    with pytest.raises(MapFormatError) as info:
        parse_text(text, source="room.txt")
    err = info.value
    assert (err.source, err.line, err.column) == ("room.txt", line, column)
    assert str(err).startswith(f"room.txt:{line}:{column}: ")
    for word in words:
        assert word in str(err)


@pytest.mark.parametrize(("text", "words"), [("", "at least one map row"),
                                             ("; only\n\n", "at least one map row"),
                                             ("##\n##\n", "at least one free tile")])
def test_empty_or_blocked_maps_are_refused(text: str, words: str) -> None:
    with pytest.raises(MapFormatError, match=words) as info:
        parse_text(text, source="x.txt")
    assert info.value.source == "x.txt"
    assert info.value.line is None
    assert isinstance(info.value, ValueError)


def test_to_text_writes_start_and_diagonal_heading() -> None:
    gmap = GridMap(np.array([[0, 1, 0], [0, 0, 0]], dtype=bool), (1, 2), 5, "two rows")
    text = to_text(gmap)
    rows = [line for line in text.splitlines() if not line.startswith(";")]
    assert rows == [".#.", "..R"]
    assert "; heading=5" in text.splitlines()
    assert parse_text(text) == gmap
    assert to_text(gmap.with_start((0, 0), 2)).splitlines()[-2:] == ["^#.", "..."]


@st.composite
def grid_maps(draw: st.DrawFn) -> GridMap:
    h = draw(st.integers(1, 9))
    w = draw(st.integers(1, 12))
    cells = draw(st.lists(st.booleans(), min_size=h * w, max_size=h * w))
    obstacles = np.array(cells, dtype=bool).reshape(h, w)
    free = np.argwhere(~obstacles)
    if len(free) == 0:
        obstacles[draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))] = False
        free = np.argwhere(~obstacles)
    start = free[draw(st.integers(0, len(free) - 1))]
    return GridMap(obstacles, (int(start[0]), int(start[1])), draw(st.integers(0, 7)), "random")


@settings(max_examples=150, deadline=None)
@given(grid_maps())
def test_round_trip_is_exact(gmap: GridMap) -> None:
    back = parse_text(to_text(gmap))
    assert back == gmap
    assert back.heading == gmap.heading
    assert back.start == gmap.start
    np.testing.assert_array_equal(back.obstacles, gmap.obstacles)


def test_write_and_read_file(tmp_path: Path) -> None:
    gmap = GridMap(np.eye(3, 6, dtype=bool), (2, 5), 7, "diag")
    path = tmp_path / "lab.txt"
    write_text(gmap, path)
    back = read_text(path)
    assert back == gmap
    assert back.name == "lab"


def test_read_errors_name_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.txt"
    path.write_text("..\n.?\n", encoding="utf-8")
    with pytest.raises(MapFormatError) as info:
        read_text(path)
    assert (info.value.source, info.value.line, info.value.column) == (str(path), 2, 2)
    with pytest.raises(MapFormatError, match="no such file") as missing:
        read_text(tmp_path / "missing.txt")
    assert missing.value.source == str(tmp_path / "missing.txt")
    assert issubclass(MapFormatError, MapError)


# ---------------------------------------------------------------- issue 29: hostile characters
def _load_error(tmp_path: Path, text: str, name: str = "room.txt") -> MapFormatError:
    from components.env.maps.loader import load_map

    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MapFormatError) as info:
        load_map(path)
    return info.value


@pytest.mark.parametrize("value", ["\u00b2", "1\u00b2", "\u0663"])  # superscript two, Arabic-Indic three
def test_text_format__a_non_ascii_digit_heading_is_a_one_line_error(tmp_path: Path, value: str) -> None:
    # str.isdigit() accepts them and int() refused "²" with its own traceback.
    error = _load_error(tmp_path, f"; heading={value}\n...\n.R.\n")
    assert (error.line, error.column) == (1, 11)
    assert f"expected a heading 0..7 after 'heading=', got {value!r}" in str(error)


@pytest.mark.parametrize("char, name", [("\x0c", "a control character"), ("\u2028", "LINE SEPARATOR"),
                                        ("\x85", "a control character"), ("\u2029", "PARAGRAPH SEPARATOR")])
def test_text_format__a_line_separator_inside_a_row_is_an_unknown_tile_not_a_line_break(
        tmp_path: Path, char: str, name: str) -> None:
    # str.splitlines() broke the row in two: "..." then ".", a ragged map or a silently different one.
    error = _load_error(tmp_path, f"....\n..{char}.\n....\n")
    assert (error.line, error.column) == (2, 3)
    assert f"unknown tile character {char!r} ({name})" in str(error)


def test_text_format__a_trailing_separator_is_reported_too(tmp_path: Path) -> None:
    error = _load_error(tmp_path, "...\n...\x0c\n")
    assert (error.line, error.column) == (2, 4)


def test_text_format__crlf_line_ends_and_trailing_spaces_still_read(tmp_path: Path) -> None:
    from components.env.maps.loader import load_map

    path = tmp_path / "room.txt"
    path.write_bytes(b"; dos\r\n..#  \r\n.R.\t\r\n")
    gmap = load_map(path)
    assert gmap.shape == (2, 3) and gmap.start == (1, 1) and gmap.obstacles[0, 2]
