"""MovingAI ``.map`` files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.env.maps.errors import MapFormatError
from components.env.maps.movingai import parse_movingai, read_movingai

SAMPLE = """type octile
height 4
width 6
map
@@....
@.TT.G
..W.S.
OO....
"""


def test_reads_sample(tmp_path: Path) -> None:
    path = tmp_path / "arena.map"
    path.write_text(SAMPLE, encoding="utf-8")
    gmap = read_movingai(path)
    expected = np.array([[1, 1, 0, 0, 0, 0], [1, 0, 1, 1, 0, 0], [0, 0, 1, 0, 0, 0], [1, 1, 0, 0, 0, 0]],
                        dtype=bool)
    np.testing.assert_array_equal(gmap.obstacles, expected)
    assert gmap.shape == (4, 6)
    assert gmap.name == "arena"
    assert gmap.start == (0, 2)  # first free tile in reading order
    assert gmap.heading == 0
    assert gmap.unreachable == []


def test_start_can_be_given() -> None:
    gmap = parse_movingai(SAMPLE, start=(3, 5), heading=4)
    assert (gmap.start, gmap.heading) == ((3, 5), 4)


def test_start_on_obstacle_is_refused_with_the_source() -> None:
    with pytest.raises(MapFormatError, match="obstacle") as info:
        parse_movingai(SAMPLE, source="arena.map", start=(0, 0))
    assert info.value.source == "arena.map"


def test_unreachable_tiles_are_reported() -> None:
    text = "type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n"
    gmap = parse_movingai(text)
    assert gmap.reachable_tiles == 6
    assert gmap.unreachable == [(0, 3), (0, 4), (1, 3), (1, 4), (2, 3), (2, 4)]


@pytest.mark.parametrize(
    ("text", "line", "column", "words"),
    [
        ("type grid\nheight 1\nwidth 1\nmap\n.\n", 1, 6, "'octile'"),
        ("type octile\n  height  -3\nwidth 1\nmap\n.\n", 2, 11, "integer >= 1"),
        ("type octile\nwidth 2\nmap\n..\n", 3, 1, "'height'"),
        ("type octile\nheight 1\nwidth 2\ncolour red\nmap\n..\n", 4, 1, "header line"),
        ("type octile\nheight 1\nwidth 2\n", 4, 1, "'map' line"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n.X.\n", 6, 2, "'.', 'G', 'S', '@', 'O', 'T', 'W'"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n..\n", 6, 3, "expected 3 tiles"),
        ("type octile\nheight 2\nwidth 3\nmap\n...\n....\n", 6, 4, "got 4"),
        ("type octile\nheight 3\nwidth 3\nmap\n...\n...\n", 7, 1, "expected 3 map rows"),
        ("type octile\nheight 1\nwidth 3\nmap\n...\n...\n", 6, 1, "end of file"),
        ("type octile\nheight 1\nheight 1\nwidth 3\nmap\n...\n", 3, 1, "second"),
    ],
)
def test_errors_name_line_and_column(text: str, line: int, column: int, words: str) -> None:
    with pytest.raises(MapFormatError) as info:
        parse_movingai(text, source="m.map")
    assert (info.value.source, info.value.line, info.value.column) == ("m.map", line, column)
    assert words in str(info.value)


def test_all_blocked_is_refused() -> None:
    with pytest.raises(MapFormatError, match="free tile"):
        parse_movingai("type octile\nheight 1\nwidth 2\nmap\n@T\n")


def test_a_huge_header_over_few_rows_is_refused_before_allocating() -> None:
    # 10^12 tiles would be 931 GiB: the rows are counted first.
    text = "type octile\nheight 1000000\nwidth 1000000\nmap\n...\n...\n"
    with pytest.raises(MapFormatError, match="expected 1000000 map rows"):
        parse_movingai(text, source="m.map")
    text = "type octile\nheight 2\nwidth 1000000000\nmap\n...\n...\n"
    with pytest.raises(MapFormatError, match="expected 1000000000 tiles a row"):
        parse_movingai(text, source="m.map")


@pytest.mark.parametrize("header, line, column", [("height \u00b2\nwidth 3", 2, 8), ("height 1\nwidth 3\u00b2", 3, 7)])
def test_movingai__a_non_ascii_digit_size_is_a_one_line_error(tmp_path: Path, header: str, line: int,
                                                              column: int) -> None:
    from components.env.maps.loader import load_map

    path = tmp_path / "arena.map"
    path.write_text(f"type octile\n{header}\nmap\n...\n", encoding="utf-8")
    with pytest.raises(MapFormatError, match="as an integer >= 1, got '") as info:
        load_map(path)
    assert (info.value.line, info.value.column) == (line, column)


def test_movingai__a_line_separator_inside_a_row_is_an_unknown_tile(tmp_path: Path) -> None:
    from components.env.maps.loader import load_map

    path = tmp_path / "arena.map"
    path.write_text("type octile\nheight 2\nwidth 3\nmap\n.\u2028.\n...\n", encoding="utf-8")
    with pytest.raises(MapFormatError, match=r"unknown tile character '\\u2028' \(LINE SEPARATOR\)") as info:
        load_map(path)
    assert (info.value.line, info.value.column) == (5, 2)
