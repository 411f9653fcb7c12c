"""``load_map``: built-in names and files picked by extension."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from components.env.maps.errors import MapError, MapFormatError, StartError
from components.env.maps.grid_map import GridMap
from components.env.maps.loader import load_map
from components.env.maps.rooms import BUILTIN_ROOMS, load_room
from components.env.maps.text_format import write_text


def test_builtin_name() -> None:
    assert load_map("living20") == load_room("living20")


@pytest.mark.parametrize("suffix", [".txt", ".room", ".TXT"])
def test_text_files(tmp_path: Path, suffix: str) -> None:
    gmap = GridMap(np.array([[0, 0, 1], [1, 0, 0]], dtype=bool), (1, 2), 3)
    path = tmp_path / f"hall{suffix}"
    write_text(gmap, path)
    assert load_map(path) == gmap
    assert load_map(str(path)) == gmap


def test_movingai_file(tmp_path: Path) -> None:
    path = tmp_path / "arena.map"
    path.write_text("type octile\nheight 2\nwidth 3\nmap\n@..\n...\n", encoding="utf-8")
    gmap = load_map(path)
    assert gmap.shape == (2, 3)
    assert gmap.start == (0, 1)


@pytest.mark.parametrize("suffix", [".yaml", ".yml"])
def test_ros_file(tmp_path: Path, suffix: str) -> None:
    pixels = np.full((4, 6), 254, dtype=np.uint8)
    (tmp_path / "f.pgm").write_bytes(b"P5 6 4 255\n" + pixels.tobytes())
    path = tmp_path / f"f{suffix}"
    path.write_text("image: f.pgm\nresolution: 0.5\norigin: [0, 0, 0]\n", encoding="utf-8")
    assert load_map(path).shape == (4, 6)


def test_unknown_name_lists_rooms_and_extensions() -> None:
    with pytest.raises(MapError) as info:
        load_map("no_such_room")
    message = str(info.value)
    assert "'no_such_room'" in message
    for name in BUILTIN_ROOMS:
        assert name in message
    for ext in (".txt", ".room", ".map", ".yaml", ".yml"):
        assert ext in message


def test_unsupported_extension(tmp_path: Path) -> None:
    path = tmp_path / "room.png"
    path.write_bytes(b"\x89PNG")
    with pytest.raises(MapError, match=r"expected an extension one of .*got '.png'"):
        load_map(path)
    with pytest.raises(MapError, match="expected a room name or a map file path"):
        load_map(5)  # type: ignore[arg-type]


def test_parse_errors_pass_through(tmp_path: Path) -> None:
    path = tmp_path / "bad.txt"
    path.write_text("...\n.#\n", encoding="utf-8")
    with pytest.raises(MapFormatError) as info:
        load_map(path)
    assert (info.value.line, info.value.column) == (2, 3)


def test_unreachable_tiles_are_logged(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    path = tmp_path / "split.txt"
    path.write_text("R.#..\n..#..\n", encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="components.env.maps.loader"):
        gmap = load_map(path)
    assert gmap.unreachable == [(0, 3), (0, 4), (1, 3), (1, 4)]
    assert "4 of 8 free tiles cannot be reached" in caplog.text


def test_load_map__a_given_start_moves_reachability_and_the_warning(tmp_path: Path,
                                                                    caplog: pytest.LogCaptureFixture) -> None:
    # Issue 29: env.start=[0,0] in a one-tile pocket read "coverage 100.0%" and the warning named
    # the default start (0, 2) of the large part.
    path = tmp_path / "pocket.txt"
    path.write_text(".#....\n##....\n......\n", encoding="utf-8")
    with caplog.at_level(logging.WARNING, logger="components.env.maps.loader"):
        gmap = load_map(path, start=(0, 0))
    assert gmap.start == (0, 0) and gmap.reachable_tiles == 1 and gmap.free_tiles == 15
    assert gmap.reachable_share == pytest.approx(1 / 15)
    [record] = [r for r in caplog.records if r.name == "components.env.maps.loader"]
    assert "14 of 15 free tiles cannot be reached from the start (0, 0)" in record.getMessage()
    assert "6.7% of the free floor" in record.getMessage()


def test_load_map__with_start_recomputes_what_the_start_reaches(tmp_path: Path) -> None:
    path = tmp_path / "room.txt"
    path.write_text("..#...\n###...\n......\n", encoding="utf-8")
    gmap = load_map(path)
    assert gmap.start == (0, 3) and gmap.reachable_tiles == 12
    moved = gmap.with_start((0, 1))
    assert moved.reachable_tiles == 2 and moved.unreachable == [(r, c) for r, c in zip(*np.nonzero(~gmap.obstacles))
                                                                if (r, c) not in ((0, 0), (0, 1))]


def test_load_map__a_start_on_an_obstacle_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "room.txt"
    path.write_text("..#\n...\n", encoding="utf-8")
    with pytest.raises(StartError, match=r"start \(0, 2\) is on an obstacle"):
        load_map(path, start=(0, 2))
    with pytest.raises(StartError, match=r"start \(5, 0\) is outside the 2x3 map"):
        load_map(path, start=(5, 0))


def test_load_map__a_million_one_tile_pockets_load(tmp_path: Path) -> None:
    # Issue 29: a BFS per part (250,000 of them at 1000x1000) ran past 300 s; one labelling pass now.
    # 200x200 here (10,000 pockets); benchmarks/reliability/large_rooms.py times the 1000x1000 one.
    rows = [".#" * 100 if r % 2 == 0 else "#" * 200 for r in range(200)]
    path = tmp_path / "pockets.txt"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    gmap = load_map(path)
    assert gmap.start == (0, 0) and gmap.reachable_tiles == 1 and gmap.free_tiles == 10_000
