"""Tests of the viewers: text, grid after a path, PNG panel, GIF animation.

Maps are deliberately non-square (3x5, 5x3, 24x32) so a row/col mix-up shows.
"""

from __future__ import annotations

import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from components.env.constants import CLEAN, DIRTY, OBSTACLE
from components.env.maps.grid_map import GridMap
from components.env.viewer import (
    ROBOT_ASCII,
    ROBOT_UNICODE,
    grid_after_path,
    png_layout,
    render_episode_gif,
    render_path_png,
    render_text,
)
from components.env.viewer_replay import _frame_indices

# 3x5 room:          cols 0 1 2 3 4
#             row 0:      . . . . #
#             row 1:      . # . . .
#             row 2:      . . . . .
OBST_3X5 = np.zeros((3, 5), dtype=bool)
OBST_3X5[0, 4] = True
OBST_3X5[1, 1] = True


@pytest.fixture()
def room() -> GridMap:
    return GridMap(OBST_3X5, (0, 0), 0, "room3x5")


#: A path over every free tile of the 3x5 room (one revisit, at (2, 1)).
FULL_3X5 = [(0, 0, 0), (0, 1, 0), (0, 2, 0), (0, 3, 0), (1, 4, 7), (1, 3, 4), (1, 2, 4), (2, 1, 5),
            (1, 0, 3), (2, 0, 6), (2, 1, 0), (2, 2, 0), (2, 3, 0), (2, 4, 0)]


# ----------------------------------------------------------------------------- text

def cell_char(text: str, row: int, col: int, height: int, width: int) -> str:
    """The glyph of tile (row, col) by the documented layout."""
    n_rulers = 1 if width <= 10 else 2
    line = text.splitlines()[n_rulers + row]
    return line[len(str(height - 1)) + 1 + 2 * col]


def test_text_places_robot_obstacles_and_tiles_at_row_col() -> None:
    grid = np.full((3, 5), DIRTY, dtype=np.int8)
    grid[0, 4] = OBSTACLE
    grid[1, 1] = OBSTACLE
    grid[2, 3] = CLEAN
    text = render_text(grid, position=(1, 3), heading=2)
    lines = text.splitlines()
    assert lines[0] == "  0 1 2 3 4"
    assert lines[1] == "0 . . . . #"
    assert lines[2] == "1 . # . ^ ."
    assert lines[3] == "2 . . . o ."
    assert lines[4].startswith("legend:")
    assert lines[5] == "3x5 grid: 12 dirty, 1 clean, 2 obstacle"


@pytest.mark.parametrize("heading", range(8))
def test_text_robot_glyph_per_heading(heading: int) -> None:
    grid = np.zeros((3, 5), dtype=np.int8)
    text = render_text(grid, position=(2, 4), heading=heading)
    assert cell_char(text, 2, 4, 3, 5) == ROBOT_ASCII[heading]
    assert cell_char(render_text(grid, (0, 1), heading, unicode=True), 0, 1, 3, 5) == ROBOT_UNICODE[heading]
    assert ROBOT_ASCII[::2] == (">", "^", "<", "v")


def test_text_wide_map_has_two_rulers_and_aligned_columns() -> None:
    grid = np.zeros((12, 13), dtype=np.int8)
    grid[11, 12] = OBSTACLE
    grid[10, 0] = CLEAN
    text = render_text(grid, position=(0, 11))
    lines = text.splitlines()
    assert lines[0].rstrip().endswith("1 1 1")
    assert lines[1].endswith("0 1 2")
    assert lines[2 + 11].startswith("11 ")
    assert cell_char(text, 11, 12, 12, 13) == "#"
    assert cell_char(text, 10, 0, 12, 13) == "o"
    assert cell_char(text, 0, 11, 12, 13) == "R"  # no heading given


def test_text_with_path_marks_start_and_robot(room: GridMap) -> None:
    path = [(0, 0, 0), (0, 1, 0), (1, 2, 7), (2, 3, 7)]
    text = render_text(grid_after_path(room, path), path=path)
    assert cell_char(text, 0, 0, 3, 5) == "S"
    assert cell_char(text, 2, 3, 3, 5) == ROBOT_ASCII[7]
    assert cell_char(text, 0, 1, 3, 5) == "o"
    assert cell_char(text, 0, 4, 3, 5) == "#"
    assert "S start" in text


def test_text_unicode_glyphs() -> None:
    grid = np.array([[DIRTY, CLEAN, OBSTACLE]], dtype=np.int8)
    text = render_text(grid, unicode=True)
    assert text.splitlines()[1] == "0 · ○ █"


@pytest.mark.parametrize("bad, what", [
    (np.zeros((3, 5), dtype=np.float32), "dtype"),
    (np.zeros((3, 5), dtype=bool), "dtype"),
    (np.zeros((2, 3, 5), dtype=np.int8), "shape"),
    (np.zeros((0, 5), dtype=np.int8), "shape"),
    (np.full((3, 5), 7, dtype=np.int8), "tile codes"),
])
def test_text_rejects_bad_grid(bad: np.ndarray, what: str) -> None:
    with pytest.raises(ValueError, match=what):
        render_text(bad)


def test_text_rejects_robot_on_obstacle_or_outside() -> None:
    grid = np.zeros((3, 5), dtype=np.int8)
    grid[1, 1] = OBSTACLE
    with pytest.raises(ValueError, match="free tile"):
        render_text(grid, position=(1, 1))
    with pytest.raises(ValueError, match="free tile"):
        render_text(grid, position=(4, 1))  # row 4 exists only if rows and cols were swapped
    with pytest.raises(ValueError, match="heading"):
        render_text(grid, position=(0, 0), heading=8)


# ----------------------------------------------------------------------------- grid after path

def test_grid_after_path_codes(room: GridMap) -> None:
    path = [(0, 0, 0), (0, 1, 0), (0, 2, 0), (1, 3, 7)]
    grid = grid_after_path(room, path)
    assert grid.dtype == np.int8 and grid.shape == (3, 5)
    expected = np.full((3, 5), DIRTY, dtype=np.int8)
    expected[0, 4] = expected[1, 1] = OBSTACLE
    expected[0, 0] = expected[0, 1] = expected[0, 2] = expected[1, 3] = CLEAN
    np.testing.assert_array_equal(grid, expected)
    assert (grid_after_path(room, [(0, 0, 0)]) == CLEAN).sum() == 1  # start tile is clean


def test_grid_after_path_unreachable_tiles_get_obstacle_code() -> None:
    obst = np.zeros((3, 5), dtype=bool)
    obst[:, 2] = True  # wall: cols 3-4 cannot be reached from (0, 0)
    gmap = GridMap(obst, (0, 0))
    grid = grid_after_path(gmap, [(0, 0, 0), (1, 0, 6)])
    assert (grid[:, 3:] == OBSTACLE).all()
    assert (grid[:, :2] != OBSTACLE).all()


@pytest.mark.parametrize("path, what", [
    ([(0, 0, 0), (1, 1, 7)], "obstacle"),  # (1, 1) is an obstacle
    ([(0, 0, 0), (0, 4, 0)], "obstacle"),
    ([(2, 4, 0), (3, 4, 6)], "outside"),  # row 3 does not exist in a 3x5 map
    ([(0, 0, 0), (0, -1, 4)], "outside"),
    ([(0, 0, 0), (0, 2, 0)], "at most one tile"),
    ([(0, 0, 9)], "heading"),
    ([], "at least the start"),
    ([(0, 0)], r"\[N, 3\]"),
    ([(0.0, 0.5, 0.0)], "integer"),
])
def test_bad_paths_raise(room: GridMap, path: list, what: str) -> None:
    with pytest.raises(ValueError, match=what):
        grid_after_path(room, path)


def test_bad_map_type_raises() -> None:
    with pytest.raises(TypeError, match="GridMap"):
        grid_after_path(OBST_3X5, [(0, 0, 0)])  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- PNG

YELLOW = lambda a: (a[..., 0] > 200) & (a[..., 1] > 175) & (a[..., 2] < 60)  # noqa: E731
BLUE = lambda a: (a[..., 2] > 150) & (a[..., 0] < 100)  # noqa: E731
DARK = lambda a: a[..., :3].max(axis=-1) < 60  # noqa: E731
RED = lambda a: (a[..., 0] > 180) & (a[..., 1] < 80) & (a[..., 2] < 80)  # noqa: E731


def tile_fraction(img: np.ndarray, layout, row: int, col: int, pred) -> float:
    x0, y0, x1, y1 = layout.tile_box(row, col)
    return float(pred(img[y0 + 2:y1 - 2, x0 + 2:x1 - 2]).mean())


def test_png_written_with_tile_colours_at_row_col(room: GridMap, tmp_path: Path) -> None:
    path = [(0, 0, 0), (0, 1, 0), (0, 2, 0), (1, 3, 7), (2, 3, 6)]
    out = render_path_png(room, path, tmp_path / "sub" / "p.png", title="t",
                          metrics={"steps": 4, "distance_m": 2.2})
    assert out.exists() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(out) as im:
        assert im.format == "PNG"
        img = np.asarray(im.convert("RGB"))
    layout = png_layout(room.shape, title=True, metrics=True)
    assert img.shape[:2] == (layout.height, layout.width)
    assert plt.get_fignums() == []  # figure closed
    for r, c in [(0, 4), (1, 1)]:  # obstacles
        assert tile_fraction(img, layout, r, c, DARK) > 0.85
    for r, c in [(2, 0), (1, 4), (2, 4), (1, 0)]:  # dirty: yellow circle, no blue
        assert tile_fraction(img, layout, r, c, YELLOW) > 0.2
        assert tile_fraction(img, layout, r, c, BLUE) < 0.01
    for r, c in [(0, 1), (0, 2), (1, 3)]:  # clean: blue circle, no yellow
        assert tile_fraction(img, layout, r, c, BLUE) > 0.2
        assert tile_fraction(img, layout, r, c, YELLOW) < 0.01
    assert tile_fraction(img, layout, 2, 3, RED) > 0.3  # the robot at the end
    assert tile_fraction(img, layout, 1, 1, YELLOW) == 0.0


def test_png_size_follows_map_aspect(tmp_path: Path) -> None:
    wide = GridMap(np.zeros((24, 32), dtype=bool), (0, 0), name="wide")
    tall = GridMap(np.zeros((32, 24), dtype=bool), (0, 0), name="tall")
    sizes = {}
    for gmap in (wide, tall):
        out = render_path_png(gmap, [(0, 0, 0), (0, 1, 0), (1, 1, 6)], tmp_path / f"{gmap.name}.png")
        with Image.open(out) as im:
            sizes[gmap.name] = im.size  # (width, height)
        lay = png_layout(gmap.shape, title=True)
        assert sizes[gmap.name] == (lay.width, lay.height)
        assert lay.tile_box(gmap.height - 1, gmap.width - 1)[2] <= lay.width
    assert sizes["wide"][0] > sizes["wide"][1]
    assert sizes["tall"][1] > sizes["tall"][0]
    small = png_layout((5, 5))
    assert 300 <= small.width <= 800 and small.cell == 64


def test_png_hatches_unreachable_and_rejects_bad_path(tmp_path: Path) -> None:
    obst = np.zeros((3, 5), dtype=bool)
    obst[:, 2] = True
    gmap = GridMap(obst, (0, 0))
    out = render_path_png(gmap, [(0, 0, 0), (1, 0, 6)], tmp_path / "u.png")
    img = np.asarray(Image.open(out).convert("RGB"))
    lay = png_layout(gmap.shape)
    x0, y0, x1, y1 = lay.tile_box(1, 3)
    patch = img[y0 + 2:y1 - 2, x0 + 2:x1 - 2].reshape(-1, 3)
    assert not YELLOW(patch).any() and not DARK(patch).all()
    assert len(np.unique(patch, axis=0)) >= 2  # hatch lines over grey
    with pytest.raises(ValueError, match="obstacle"):
        render_path_png(gmap, [(0, 0, 0), (0, 1, 0), (0, 2, 0)], tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


# ----------------------------------------------------------------------------- GIF

def gif_frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        frames = []
        for i in range(im.n_frames):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB")))
    return frames


def test_gif_frames_one_per_state(room: GridMap, tmp_path: Path) -> None:
    path = FULL_3X5
    assert (grid_after_path(room, path) != DIRTY).all()
    out = render_episode_gif(room, path, tmp_path / "e.gif", fps=5)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == len(path)
        width, height = im.size
    assert width > height  # 3 rows x 5 cols
    frames = gif_frames(out)
    assert not np.array_equal(frames[0], frames[-1])
    assert YELLOW(frames[0]).sum() > YELLOW(frames[len(frames) // 2]).sum() > 0
    assert YELLOW(frames[-1]).sum() == 0  # all cleaned
    assert RED(frames[0]).any() and RED(frames[-1]).any()  # the robot


def test_gif_subsamples_long_paths_quickly(tmp_path: Path) -> None:
    gmap = GridMap(np.zeros((24, 32), dtype=bool), (0, 0), name="big")
    lap = [(0, c, 0) for c in range(32)] + [(0, c, 4) for c in range(30, 0, -1)]
    path = (lap * 40)[:2001]
    start = time.perf_counter()
    out = render_episode_gif(gmap, path, tmp_path / "long.gif", max_frames=50)
    assert time.perf_counter() - start < 5.0
    with Image.open(out) as im:
        assert im.n_frames == 50


def test_frame_indices_include_first_and_last() -> None:
    idx = _frame_indices(2001, 300)
    assert len(idx) == 300 and idx[0] == 0 and idx[-1] == 2000
    assert (np.diff(idx) > 0).all()
    assert _frame_indices(7, 300).tolist() == list(range(7))


def test_gif_rejects_bad_arguments(room: GridMap, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="fps"):
        render_episode_gif(room, [(0, 0, 0)], tmp_path / "a.gif", fps=0)
    with pytest.raises(ValueError, match="max_frames"):
        render_episode_gif(room, [(0, 0, 0)], tmp_path / "a.gif", max_frames=1)
    with pytest.raises(ValueError, match="outside"):
        render_episode_gif(room, [(0, 0, 0), (0, 5, 0)], tmp_path / "a.gif")
