"""Where a map with no start puts the robot: the largest connected part of the floor (SPEC 9)."""

from __future__ import annotations

from collections import deque

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from components.env.constants import DELTAS
from components.env.env import CleaningEnv
from components.env.maps.grid_map import GridMap, default_start, reachable_mask
from components.env.maps.loader import load_map
from components.env.maps.movingai import parse_movingai
from components.env.maps.text_format import parse_text

POCKET = """\
..#.....
###.....
........
"""


def test_default_start__skips_a_pocket_for_the_largest_part():
    gmap = parse_text(POCKET)
    assert gmap.start == (0, 3) and gmap.auto_start and gmap.heading == 0
    assert gmap.reachable_tiles == 18 and gmap.free_tiles == 20
    assert abs(gmap.reachable_share - 0.9) < 1e-12


def test_default_start__ties_go_to_the_part_whose_first_tile_comes_first():
    obstacles = np.array([[c == "#" for c in row] for row in ("..#..", "#####", "..#..")])
    assert default_start(obstacles) == (0, 0)
    assert default_start(np.ones((2, 2), dtype=bool)) is None


def test_default_start__follows_the_diagonal_rule():
    # Without corner cutting the diagonal joins the two parts; with it they stay apart.
    text = ".#...\n#....\n"
    obstacles = parse_text(text).obstacles
    assert default_start(obstacles, False) == (0, 0)
    assert default_start(obstacles, True) == (0, 2)
    loose = GridMap(obstacles, None)
    strict = loose.with_rule(True)
    assert loose.start == (0, 0) and strict.start == (0, 2) and strict.reachable_tiles == 7
    # an explicit start stays where it was put
    assert GridMap(obstacles, (0, 0)).with_rule(True).start == (0, 0)
    env = CleaningEnv(loose, 1, block_corner_cutting=True, seed=0)
    assert env.maps[0].start == (0, 2)


def test_default_start__every_reader_uses_it(tmp_path):
    movingai = "type octile\nheight 3\nwidth 4\nmap\n.@..\n@@..\n....\n"
    assert parse_movingai(movingai).start == (0, 2)
    assert parse_text("R.#..\n###..\n").start == (0, 0)  # a start in the file wins
    (tmp_path / "pocket.txt").write_text(POCKET)
    assert load_map(tmp_path / "pocket.txt").start == (0, 3)


def test_text_format__a_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.txt"
    path.write_bytes("\ufeff; written by an editor\n...\n.R.\n".encode("utf-8"))
    gmap = load_map(path)
    assert gmap.shape == (2, 3) and gmap.start == (1, 1)
    mai = tmp_path / "bom.map"
    mai.write_bytes(b"\xef\xbb\xbftype octile\nheight 1\nwidth 2\nmap\n..\n")
    assert load_map(mai).shape == (1, 2)


def test_map__a_one_tile_room_loads():
    gmap = parse_text(".\n")
    assert gmap.shape == (1, 1) and gmap.start == (0, 0) and gmap.reachable_tiles == 1


# ---------------------------------------------------------------- issue 29: one labelling pass

def _reference_reach(obstacles: np.ndarray, start: tuple[int, int], block: bool) -> np.ndarray:
    """The SPEC's move rules as a plain Python BFS (what grid_map did before its compiled flood)."""
    h, w = obstacles.shape
    seen = np.zeros((h, w), dtype=bool)
    seen[start] = True
    queue = deque([start])
    while queue:
        r, c = queue.popleft()
        for dr, dc in DELTAS:
            nr, nc = r + dr, c + dc
            if not (0 <= nr < h and 0 <= nc < w) or obstacles[nr, nc] or seen[nr, nc]:
                continue
            if block and dr and dc and (obstacles[r, nc] or obstacles[nr, c]):
                continue
            seen[nr, nc] = True
            queue.append((nr, nc))
    return seen


def _reference_start(obstacles: np.ndarray, block: bool) -> tuple[int, int] | None:
    best, seen = None, np.zeros_like(obstacles)
    for r, c in zip(*np.nonzero(~obstacles)):
        if seen[r, c]:
            continue
        part = _reference_reach(obstacles, (int(r), int(c)), block)
        seen |= part
        if best is None or part.sum() > best[0]:
            best = (int(part.sum()), (int(r), int(c)))
    return None if best is None else best[1]


@settings(max_examples=150, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 9), st.integers(1, 9)), elements=st.booleans()), st.booleans())
def test_default_start__labelling_matches_a_bfs_per_part(obstacles, block):
    assert default_start(obstacles, block) == _reference_start(obstacles, block)
    for r, c in list(zip(*np.nonzero(~obstacles)))[:5]:
        np.testing.assert_array_equal(reachable_mask(obstacles, (int(r), int(c)), block),
                                      _reference_reach(obstacles, (int(r), int(c)), block))
