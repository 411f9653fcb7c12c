"""Grid/path checks, the grid after a path, and a terminal rendering of a grid.

This module is the base of the viewer (``components.env.viewer`` re-exports it): it owns
the input checks shared with the picture renderers in ``viewer_image``.

A *path* is a sequence of ``(row, col, heading)`` states, the start state first and one
entry per step, so ``len(path) == steps + 1``. Consecutive states are at most one tile
apart (8-connected), as every env step is.

Text layout of :func:`render_text` (every tile is one glyph followed by one space)::

         1 1      <- tens of the column index (only when the map is wider than 10)
     0 1 ... 0 1  <- units of the column index
   0 # # # . o    <- row index, right-aligned, one space, then the tiles
   ...
   legend: ...
   HxW grid: D dirty, C clean, O obstacle

Row ``r`` is line ``n_rulers + r`` (``n_rulers`` is 1 for width <= 10, else 2) and column
``c`` is character ``len(str(H - 1)) + 1 + 2 * c`` of that line.

ASCII glyphs (default): ``#`` obstacle, ``.`` dirty, ``o`` clean, ``S`` start of the path,
robot ``>`` E, ``^`` N, ``<`` W, ``v`` S; diagonals show the heading number
(``1`` NE, ``3`` NW, ``5`` SW, ``7`` SE), ``R`` when the heading is unknown.
Unicode glyphs (``unicode=True``): ``█`` ``·`` ``○`` and arrows ``→ ↗ ↑ ↖ ← ↙ ↓ ↘``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from components.env.constants import CLEAN, DIRTY, HEADING_NAMES, N_HEADINGS, OBSTACLE, UNKNOWN
from components.env.maps.grid_map import GridMap

#: Robot glyph per heading 0..7 (E, NE, N, NW, W, SW, S, SE).
ROBOT_ASCII: tuple[str, ...] = (">", "1", "^", "3", "<", "5", "v", "7")
ROBOT_UNICODE: tuple[str, ...] = ("→", "↗", "↑", "↖", "←", "↙", "↓", "↘")
#: Tile glyphs indexed by tile code (DIRTY, CLEAN, OBSTACLE).
TILES_ASCII: tuple[str, ...] = (".", "o", "#")
TILES_UNICODE: tuple[str, ...] = ("·", "○", "█")
START_GLYPH: str = "S"
UNKNOWN_HEADING_GLYPH: str = "R"
#: A tile the range sensor has not shown yet (``render_text(..., known=...)``).
UNSEEN_ASCII, UNSEEN_UNICODE = "?", "░"

State = tuple[int, int, int]


def check_grid(grid: np.ndarray) -> np.ndarray:
    """Check a tile grid and return it as an int8 array.

    Args:
        grid: integer array ``[H, W]`` of tile codes DIRTY/CLEAN/OBSTACLE.

    Returns:
        The grid as int8 ``[H, W]``.

    Raises:
        ValueError: not 2-D and non-empty, not an integer dtype, or unknown tile codes.
    """
    arr = np.asarray(grid)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"expected a non-empty 2-D grid [H, W], got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"expected an integer (int8) grid of tile codes, got dtype {arr.dtype}")
    bad = ~np.isin(arr, (DIRTY, CLEAN, OBSTACLE))
    if bad.any():
        r, c = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"expected tile codes {DIRTY}/{CLEAN}/{OBSTACLE} (dirty/clean/obstacle), "
                         f"got {int(arr[r, c])} at (row, col) ({r}, {c})")
    return arr.astype(np.int8, copy=False)


def check_path(path: Sequence[State], obstacles: np.ndarray) -> np.ndarray:
    """Check a path of ``(row, col, heading)`` states against an obstacle mask.

    Args:
        path: the states, start first; at least one.
        obstacles: bool ``[H, W]``, True on obstacles.

    Returns:
        int64 array ``[N, 3]`` of the states.

    Raises:
        TypeError: ``path`` is not a sequence.
        ValueError: empty, not ``(row, col, heading)`` integer triples, a tile outside
            the map or on an obstacle, a heading outside 0..7, or a jump of more than
            one tile between consecutive states.
    """
    if isinstance(path, (str, bytes)) or not hasattr(path, "__len__"):
        raise TypeError(f"expected a sequence of (row, col, heading) states, got {type(path).__name__}")
    if len(path) == 0:
        raise ValueError("expected a path with at least the start state, got an empty path")
    arr = np.asarray(path)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"expected (row, col, heading) states, shape [N, 3], got shape {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"expected integer (row, col, heading) states, got dtype {arr.dtype}")
    arr = arr.astype(np.int64)
    h, w = obstacles.shape
    for i, (r, c, hd) in enumerate(arr.tolist()):
        if not (0 <= r < h and 0 <= c < w):
            raise ValueError(f"path[{i}] = {(r, c, hd)}: expected 0 <= row < {h} and 0 <= col < {w}, "
                             f"got a tile outside the {h}x{w} map")
        if obstacles[r, c]:
            raise ValueError(f"path[{i}] = {(r, c, hd)}: expected a free tile, got an obstacle")
        if not 0 <= hd < N_HEADINGS:
            raise ValueError(f"path[{i}] = {(r, c, hd)}: expected heading in 0..7, got {hd}")
    jumps = np.abs(np.diff(arr[:, :2], axis=0)).max(axis=1) if len(arr) > 1 else np.zeros(0)
    if (jumps > 1).any():
        i = int(np.argmax(jumps > 1))
        raise ValueError(f"path[{i}] -> path[{i + 1}]: expected a move of at most one tile, got "
                         f"{tuple(arr[i, :2].tolist())} -> {tuple(arr[i + 1, :2].tolist())}")
    return arr


def _check_gmap(gmap: GridMap) -> None:
    if not isinstance(gmap, GridMap):
        raise TypeError(f"expected a GridMap, got {type(gmap).__name__}")


def grid_after_path(gmap: GridMap, path: Sequence[State]) -> np.ndarray:
    """The tile grid after the robot has followed ``path`` from an all-dirty room.

    Tiles on the path are CLEAN, other reachable tiles DIRTY, obstacles OBSTACLE. Free
    tiles the start cannot reach can never be cleaned and are left out of coverage
    (SPEC section 9): they get the OBSTACLE code here; pictures draw them apart using
    ``gmap.reachable``. A tile the path visits is clean even if it is "unreachable"
    from ``gmap.start`` (a path may start elsewhere).

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first.

    Returns:
        int8 ``[H, W]`` grid of tile codes.

    Raises:
        TypeError: ``gmap`` is not a GridMap.
        ValueError: a bad path (see :func:`check_path`).
    """
    _check_gmap(gmap)
    states = check_path(path, gmap.obstacles)
    grid = np.full(gmap.shape, OBSTACLE, dtype=np.int8)
    grid[gmap.reachable] = DIRTY
    grid[states[:, 0], states[:, 1]] = CLEAN
    return grid


def _legend(tiles: Sequence[str], robots: Sequence[str], with_start: bool) -> str:
    parts = [f"{tiles[OBSTACLE]} obstacle", f"{tiles[DIRTY]} dirty", f"{tiles[CLEAN]} clean"]
    if with_start:
        parts.append(f"{START_GLYPH} start")
    robot = " ".join(f"{g}{name}" for g, name in zip(robots, HEADING_NAMES))
    return "legend: " + "  ".join(parts) + f"  robot: {robot}"


def _col_rulers(width: int, indent: int) -> list[str]:
    units = " ".join(str(c % 10) for c in range(width))
    if width <= 10:
        return [" " * indent + units]
    tens = " ".join(str(c // 10) if c >= 10 else " " for c in range(width))
    return [(" " * indent + tens).rstrip(), " " * indent + units]


def _robot_state(position: tuple[int, int] | None, heading: int | None,
                 states: np.ndarray | None) -> tuple[tuple[int, int] | None, int | None]:
    if position is None and states is not None:
        position = (int(states[-1, 0]), int(states[-1, 1]))
        heading = int(states[-1, 2]) if heading is None else heading
    if heading is not None and not (isinstance(heading, (int, np.integer)) and 0 <= heading < N_HEADINGS):
        raise ValueError(f"expected heading in 0..7 or None, got {heading!r}")
    return position, None if heading is None else int(heading)


def render_text(grid: np.ndarray, position: tuple[int, int] | None = None, heading: int | None = None,
                path: Sequence[State] | None = None, unicode: bool = False, known: np.ndarray | None = None) -> str:
    """A readable terminal picture of a tile grid, with rulers and a legend.

    Args:
        grid: int8 ``[H, W]`` of tile codes (DIRTY=0, CLEAN=1, OBSTACLE=2).
        position: ``(row, col)`` of the robot; defaults to the last state of ``path``.
        heading: robot heading 0..7; defaults to the last state's heading when
            ``position`` is taken from ``path``; ``None`` draws ``R``.
        path: optional ``(row, col, heading)`` states; its first tile is marked ``S``
            (unless the robot stands there).
        unicode: use box/arrow glyphs instead of ASCII.
        known: the env's known map ``[H, W]`` with a range sensor: tiles it holds as unknown
            (code 3) are drawn ``?`` (``░``), whatever the grid says.

    Returns:
        The picture as lines joined by ``"\\n"`` (layout in the module docstring).

    Raises:
        ValueError: a bad grid, path, heading, or a robot outside the map or on an obstacle.
    """
    g = check_grid(grid)
    h, w = g.shape
    states = None if path is None else check_path(path, g == OBSTACLE)
    position, heading = _robot_state(position, heading, states)
    tiles, robots = (TILES_UNICODE, ROBOT_UNICODE) if unicode else (TILES_ASCII, ROBOT_ASCII)
    cells = [[tiles[v] for v in row] for row in g.tolist()]
    unseen = None if known is None else np.asarray(known) == UNKNOWN
    if unseen is not None:
        if unseen.shape != g.shape:
            raise ValueError(f"known: expected the grid's shape {g.shape}, got {unseen.shape}")
        for r, c in np.argwhere(unseen):
            cells[r][c] = UNSEEN_UNICODE if unicode else UNSEEN_ASCII
    if states is not None:
        cells[int(states[0, 0])][int(states[0, 1])] = START_GLYPH
    if position is not None:
        r, c = int(position[0]), int(position[1])
        if not (0 <= r < h and 0 <= c < w) or g[r, c] == OBSTACLE:
            raise ValueError(f"expected the robot on a free tile of the {h}x{w} map, got {(r, c)}")
        cells[r][c] = UNKNOWN_HEADING_GLYPH if heading is None else robots[heading]
    rw = len(str(h - 1))
    lines = _col_rulers(w, rw + 1)
    lines += [f"{r:>{rw}} " + " ".join(row) for r, row in enumerate(cells)]
    lines.append(_legend(tiles, robots, states is not None))
    if unseen is not None:
        lines[-1] += f"  {UNSEEN_UNICODE if unicode else UNSEEN_ASCII} not seen yet"
    counts = [int((g == code).sum()) for code in (DIRTY, CLEAN, OBSTACLE)]
    lines.append(f"{h}x{w} grid: {counts[0]} dirty, {counts[1]} clean, {counts[2]} obstacle"
                 + ("" if unseen is None else f"; {int(unseen.sum())} not seen yet"))
    return "\n".join(lines)
