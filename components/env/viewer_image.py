"""Pictures of an episode: a Fig. 11-style PNG panel and an animated GIF.

Colours follow the paper (Fig. 2, Fig. 11): dirty tiles are yellow circles on a light
background, clean tiles blue circles, obstacles black; free tiles the start cannot reach
are grey and hatched. The robot is a red square with a white dot on its heading side.
``x`` is the column, ``y`` the row, row 0 at the top.

The PNG has a fixed pixel layout (see :func:`png_layout`), so a tile's pixels can be
found without reading the axes back. The GIF frames are drawn straight into palette
images with numpy and Pillow, so long episodes render in about a second.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import os

import matplotlib

if "inline" not in os.environ.get("MPLBACKEND", ""):  # a notebook kernel keeps its inline plots
    matplotlib.use("Agg")  # no display: pictures are files
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection, LineCollection  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap, to_rgb  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

from components.env.constants import CLEAN, DELTAS, DIRTY, OBSTACLE  # noqa: E402
from components.env.maps.grid_map import GridMap  # noqa: E402
from components.env.viewer_text import State, _check_gmap, check_path, grid_after_path  # noqa: E402

#: Tile colours (hex) shared by the PNG and the GIF.
COLORS: dict[str, str] = {
    "dirty_bg": "#fbf5dc", "dirty": "#f2c200", "clean_bg": "#dce8f8", "clean": "#2e6bd1",
    "obstacle": "#141414", "unreachable": "#a8a8a8", "hatch": "#6e6e6e", "grid": "#c9c4b4",
    "robot": "#d62020", "dot": "#ffffff", "start": "#1e9e4a", "text": "#202020", "bg": "#ffffff",
    "trail": "#c2185b",
}
PATH_CMAP = LinearSegmentedColormap.from_list("path", ["#ff9a1f", "#e0245e", "#5b0a91"])
DPI = 100
_CIRCLE = 0.62  # circle diameter, in tiles
_UNREACHABLE = 3  # pseudo tile code for free tiles the start cannot reach


@dataclass(frozen=True)
class PngLayout:
    """Pixel geometry of a :func:`render_path_png` picture.

    Attributes:
        width, height: image size in pixels.
        cell: side of one tile in pixels.
        left, top: pixel of the map's top-left corner.
    """

    width: int
    height: int
    cell: int
    left: int
    top: int

    def tile_box(self, row: int, col: int) -> tuple[int, int, int, int]:
        """Pixel box ``(x0, y0, x1, y1)`` (end exclusive) of tile ``(row, col)``."""
        x0, y0 = self.left + col * self.cell, self.top + row * self.cell
        return x0, y0, x0 + self.cell, y0 + self.cell

    def tile_centre(self, row: int, col: int) -> tuple[int, int]:
        """Pixel ``(x, y)`` at the centre of tile ``(row, col)``."""
        return self.left + col * self.cell + self.cell // 2, self.top + row * self.cell + self.cell // 2


def png_layout(shape: tuple[int, int], title: bool = True, metrics: bool = False) -> PngLayout:
    """The pixel layout :func:`render_path_png` uses for a map of ``shape``.

    Tiles are ``clip(720 // max(H, W), 6, 64)`` pixels, so a 5x5 room and a 24x32 one
    both come out between about 400 and 800 pixels wide.

    Args:
        shape: ``(H, W)`` of the map.
        title: whether a title line is drawn.
        metrics: whether a metrics line is drawn.
    """
    h, w = shape
    cell = int(np.clip(720 // max(h, w), 6, 64))
    top = 12 + 24 * bool(title) + 18 * bool(metrics)
    left, right, bottom = 48, 24, 88
    left += max(0, 400 - (left + w * cell + right)) // 2  # small maps: keep the legend room
    return PngLayout(width=max(left + w * cell + right, 400), height=top + h * cell + bottom,
                     cell=cell, left=left, top=top)


def _tile_codes(gmap: GridMap, states: np.ndarray) -> np.ndarray:
    codes = grid_after_path(gmap, states.tolist())
    codes[~gmap.obstacles & (codes == OBSTACLE)] = _UNREACHABLE
    return codes


_UNITS = {"_m": " m", "_pct": " %", "_percent": " %", "_s": " s"}


def _format_metrics(metrics: Mapping[str, object]) -> str:
    """``{"distance_m": 201.04, "steps": 412}`` -> ``"distance: 201.0 m   steps: 412"``."""
    parts = []
    for key, value in metrics.items():
        key, unit = str(key), ""
        for suffix, u in _UNITS.items():
            if key.endswith(suffix) and len(key) > len(suffix):
                key, unit = key[: -len(suffix)], u
                break
        if isinstance(value, (bool, np.bool_)):
            text = "yes" if value else "no"
        elif isinstance(value, (float, np.floating)):
            text = f"{value:,.1f}" if abs(value) >= 1 else f"{value:.3g}"
        else:
            text = str(value)
        parts.append(f"{key.replace('_', ' ')}: {text}{unit}")
    return "   ".join(parts)


def _draw_tiles(ax: plt.Axes, codes: np.ndarray) -> None:
    h, w = codes.shape
    palette = np.array([to_rgb(COLORS[k]) for k in ("dirty_bg", "clean_bg", "obstacle", "unreachable")])
    ax.imshow(palette[codes], extent=(-0.5, w - 0.5, h - 0.5, -0.5), interpolation="nearest", zorder=0)
    for r, c in np.argwhere(codes == _UNREACHABLE):
        ax.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, fill=False, hatch="///", lw=0,
                               edgecolor=COLORS["hatch"], zorder=1))
    for code, color in ((DIRTY, COLORS["dirty"]), (CLEAN, COLORS["clean"])):
        rc = np.argwhere(codes == code)
        if len(rc):
            n = len(rc)
            ax.add_collection(EllipseCollection(
                np.full(n, _CIRCLE), np.full(n, _CIRCLE), np.zeros(n), units="xy",
                offsets=rc[:, ::-1].astype(float), offset_transform=ax.transData,
                facecolors=color, edgecolors="none", zorder=2))
    ax.add_collection(LineCollection(
        [[(x, -0.5), (x, h - 0.5)] for x in np.arange(-0.5, w)]
        + [[(-0.5, y), (w - 0.5, y)] for y in np.arange(-0.5, h)],
        colors=COLORS["grid"], linewidths=0.5, zorder=1.5))


def _draw_path(ax: plt.Axes, states: np.ndarray, cell: int) -> None:
    xy = states[:, 1::-1].astype(float)  # (col, row) = (x, y)
    moved = np.any(xy[1:] != xy[:-1], axis=1)
    if not moved.any():
        return
    segs = np.stack([xy[:-1], xy[1:]], axis=1)[moved]
    frac = np.linspace(0.0, 1.0, len(segs))
    width = max(1.0, 0.09 * cell * 72 / DPI)
    ax.add_collection(LineCollection(segs, colors=PATH_CMAP(frac), linewidths=width,
                                     capstyle="round", joinstyle="round", alpha=0.9, zorder=3))
    every = max(1, len(segs) // 40)
    pick = segs[::every]
    mid, vec = pick.mean(axis=1), pick[:, 1] - pick[:, 0]
    ax.quiver(mid[:, 0], mid[:, 1], vec[:, 0], vec[:, 1], color=PATH_CMAP(frac[::every]),
              angles="xy", scale_units="xy", scale=1 / 0.28, pivot="mid", units="xy",
              width=0.02, headwidth=9, headlength=8, headaxislength=7, zorder=3.5)


def _draw_robot(ax: plt.Axes, state: Sequence[int], face: str, size: float = 0.7) -> None:
    r, c, hd = (int(v) for v in state)
    ax.add_patch(Rectangle((c - size / 2, r - size / 2), size, size, facecolor=face,
                           edgecolor="white", lw=0.8, zorder=4))
    dr, dc = DELTAS[hd]
    ax.add_patch(plt.Circle((c + 0.22 * dc, r + 0.22 * dr), 0.1, color=COLORS["dot"], zorder=5))


def _legend(fig: plt.Figure, lay: PngLayout, shape: tuple[int, int], has_unreachable: bool) -> None:
    handles = [Patch(facecolor=COLORS["dirty"], label="dirty"), Patch(facecolor=COLORS["clean"], label="clean"),
               Patch(facecolor=COLORS["obstacle"], label="obstacle")]
    if has_unreachable:
        handles.append(Patch(facecolor=COLORS["unreachable"], hatch="///", label="unreachable"))
    handles += [Patch(facecolor=COLORS["start"], label="start"), Patch(facecolor=COLORS["robot"], label="end"),
                Line2D([], [], color=PATH_CMAP(0.0), lw=2, label="path: first"),
                Line2D([], [], color=PATH_CMAP(1.0), lw=2, label="path: last")]
    x = (lay.left + shape[1] * lay.cell / 2) / lay.width
    y = 1 - (lay.top + shape[0] * lay.cell + 34) / lay.height
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(x, y), ncol=4, fontsize=7,
               frameon=False, handlelength=1.2, columnspacing=1.0)


def _setup_axes(fig: plt.Figure, lay: PngLayout, shape: tuple[int, int]) -> plt.Axes:
    h, w = shape
    ax = fig.add_axes((lay.left / lay.width, 1 - (lay.top + h * lay.cell) / lay.height,
                       w * lay.cell / lay.width, h * lay.cell / lay.height))
    ax.set_xlim(-0.5, w - 0.5)
    ax.set_ylim(h - 0.5, -0.5)
    ax.set_aspect("auto")
    step = 1 if max(h, w) <= 12 else 2 if max(h, w) <= 24 else 5
    ax.set_xticks(range(0, w, step))
    ax.set_yticks(range(0, h, step))
    ax.tick_params(labelsize=7, length=2, pad=1)
    ax.set_xlabel("col", fontsize=8, labelpad=1)
    ax.set_ylabel("row", fontsize=8, labelpad=1)
    return ax


def render_path_png(gmap: GridMap, path: Sequence[State], out: str | Path, title: str | None = None,
                    metrics: Mapping[str, object] | None = None) -> Path:
    """Draw the room after ``path`` as one Fig. 11-style panel and save it as a PNG.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first.
        out: file to write (parent folders are created).
        title: title line; defaults to ``"<name> (HxW)"``.
        metrics: optional small text line, e.g. ``{"steps": 412, "distance_m": 201.0}``.

    Returns:
        The path of the written file. Its layout is ``png_layout(gmap.shape, True, bool(metrics))``.

    Raises:
        TypeError: ``gmap`` is not a GridMap.
        ValueError: a bad path (see :func:`~components.env.viewer_text.check_path`).
    """
    _check_gmap(gmap)
    states = check_path(path, gmap.obstacles)
    codes = _tile_codes(gmap, states)
    lay = png_layout(gmap.shape, True, bool(metrics))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(lay.width / DPI, lay.height / DPI), dpi=DPI, facecolor=COLORS["bg"])
    try:
        ax = _setup_axes(fig, lay, gmap.shape)
        _draw_tiles(ax, codes)
        _draw_path(ax, states, lay.cell)
        _draw_robot(ax, states[0], COLORS["start"], 0.56)
        _draw_robot(ax, states[-1], COLORS["robot"])
        _legend(fig, lay, gmap.shape, bool((codes == _UNREACHABLE).any()))
        head = title if title is not None else f"{gmap.name} ({gmap.height}x{gmap.width})"
        fig.text(0.5, 1 - 6 / lay.height, head, ha="center", va="top", fontsize=11, color=COLORS["text"])
        if metrics:
            fig.text(0.5, 1 - 32 / lay.height, _format_metrics(metrics), ha="center", va="top",
                     fontsize=8, color=COLORS["text"])
        fig.savefig(out, dpi=DPI, format="png", facecolor=fig.get_facecolor())
    finally:
        plt.close(fig)
    return out


# ----------------------------------------------------------------------------- GIF

_GIF_KEYS = ("bg", "dirty_bg", "dirty", "clean_bg", "clean", "obstacle", "unreachable", "hatch",
             "grid", "robot", "dot", "text", "trail", "start")
_IX = {k: i for i, k in enumerate(_GIF_KEYS)}
_HEADER = 18  # pixels of the text strip above the map
_TAIL = 8  # moves of trail drawn behind the robot


def _gif_palette() -> list[int]:
    rgb = [int(round(255 * v)) for k in _GIF_KEYS for v in to_rgb(COLORS[k])]
    return rgb + [0] * (768 - len(rgb))


def _sprites(cell: int) -> np.ndarray:
    """Palette-index tiles ``[4, cell, cell]`` for dirty, clean, obstacle, unreachable."""
    yy, xx = np.mgrid[0:cell, 0:cell] + 0.5
    disc = (yy - cell / 2) ** 2 + (xx - cell / 2) ** 2 <= (_CIRCLE * cell / 2) ** 2
    out = np.empty((4, cell, cell), dtype=np.uint8)
    for code, bg, fg in ((DIRTY, "dirty_bg", "dirty"), (CLEAN, "clean_bg", "clean")):
        out[code] = np.where(disc, _IX[fg], _IX[bg])
    out[OBSTACLE] = _IX["obstacle"]
    stripes = ((yy + xx).astype(int) % 6) < 2
    out[_UNREACHABLE] = np.where(stripes, _IX["hatch"], _IX["unreachable"])
    if cell >= 8:
        for code in (DIRTY, CLEAN, _UNREACHABLE):
            out[code, -1, :] = out[code, :, -1] = _IX["grid"]
    return out


def _frame_indices(n: int, max_frames: int) -> np.ndarray:
    """Evenly spread indices into ``range(n)``, first and last included, at most ``max_frames``."""
    if n <= max_frames:
        return np.arange(n)
    return np.round(np.linspace(0, n - 1, max_frames)).astype(np.int64)


def _first_visits(states: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """int64 ``[H, W]``: the first path index at each tile, ``len(states)`` where never visited."""
    flat = states[:, 0] * shape[1] + states[:, 1]
    tiles, first = np.unique(flat, return_index=True)
    out = np.full(shape[0] * shape[1], len(states), dtype=np.int64)
    out[tiles] = first
    return out.reshape(shape)


def _gif_frame(base: np.ndarray, first: np.ndarray, k: int, states: np.ndarray, sprites: np.ndarray,
               label: str) -> Image.Image:
    h, w = base.shape
    cell = sprites.shape[1]
    codes = np.where(first <= k, CLEAN, base)
    tiles = sprites[codes].transpose(0, 2, 1, 3).reshape(h * cell, w * cell)
    arr = np.full((_HEADER + h * cell, w * cell), _IX["bg"], dtype=np.uint8)
    arr[_HEADER:] = tiles
    img = Image.frombytes("P", (arr.shape[1], arr.shape[0]), arr.tobytes())
    draw = ImageDraw.Draw(img)
    draw.text((3, 3), label, fill=_IX["text"], font=ImageFont.load_default())

    def centre(state: np.ndarray) -> tuple[float, float]:
        return (state[1] + 0.5) * cell, _HEADER + (state[0] + 0.5) * cell

    tail = [centre(s) for s in states[max(0, k - _TAIL):k + 1]]
    if len(tail) > 1:
        draw.line(tail, fill=_IX["trail"], width=max(1, cell // 8))
    (x, y), half = centre(states[k]), 0.36 * cell
    draw.rectangle((x - half, y - half, x + half, y + half), fill=_IX["robot"])
    dr, dc = DELTAS[int(states[k, 2])]
    dx, dy, rad = x + 0.22 * cell * dc, y + 0.22 * cell * dr, max(1.0, 0.11 * cell)
    draw.ellipse((dx - rad, dy - rad, dx + rad, dy + rad), fill=_IX["dot"])
    return img


def render_episode_gif(gmap: GridMap, path: Sequence[State], out: str | Path, fps: int = 10,
                       max_frames: int = 300) -> Path:
    """Animate an episode as a GIF: tiles turn clean as they are visited, the robot moves.

    Frame ``i`` shows the room after ``path[k]`` for an index ``k``; when the path has more
    than ``max_frames`` states, ``k`` runs over evenly spread indices, first and last
    included. Each frame has a text line with the step and the coverage; the last frame
    is held for 1.5 s.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first.
        out: file to write (parent folders are created).
        fps: frames per second, >= 1.
        max_frames: most frames in the file, >= 2.

    Returns:
        The path of the written file.

    Raises:
        TypeError: ``gmap`` is not a GridMap.
        ValueError: a bad path, ``fps`` < 1 or ``max_frames`` < 2.
    """
    _check_gmap(gmap)
    if not (isinstance(fps, (int, np.integer)) and fps >= 1):
        raise ValueError(f"expected fps an integer >= 1, got {fps!r}")
    if not (isinstance(max_frames, (int, np.integer)) and max_frames >= 2):
        raise ValueError(f"expected max_frames an integer >= 2, got {max_frames!r}")
    episode = EpisodeFrames(gmap, path)
    frames = [episode[k] for k in _frame_indices(len(episode), int(max_frames)).tolist()]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    durations = [int(1000 / fps)] * (len(frames) - 1) + [1500]
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:], duration=durations,
                   loop=0, optimize=False, disposal=1)
    return out


class EpisodeFrames:
    """The frames of an episode, one a path state, drawn on demand (the GIF's and the replay's).

    ``frames[k]`` is a palette image of the room after ``path[k]``: tiles visited so far
    clean, the robot with a short trail, and a text line with the step and the coverage.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first.
        cell: pixels a tile (default: the room fits in about 480 pixels).

    Raises:
        TypeError: ``gmap`` is not a GridMap.
        ValueError: a bad path.
    """

    def __init__(self, gmap: GridMap, path: Sequence[State], cell: int | None = None) -> None:
        _check_gmap(gmap)
        self.gmap = gmap
        self.states = check_path(path, gmap.obstacles)
        base = _tile_codes(gmap, self.states[:1])
        base[base == CLEAN] = DIRTY  # the start tile becomes clean through ``first`` like the rest
        self._base = base
        self._first = _first_visits(self.states, gmap.shape)
        self._sprites = _sprites(int(np.clip(480 // max(gmap.shape), 4, 40)) if cell is None else int(cell))
        self._palette = _gif_palette()

    def __len__(self) -> int:
        return len(self.states)

    def clean_tiles(self, k: int) -> int:
        """Reachable tiles clean after ``path[k]``."""
        return int(((self._first <= k) & self.gmap.reachable).sum())

    def __getitem__(self, k: int) -> Image.Image:
        if not 0 <= k < len(self.states):
            raise IndexError(f"expected a frame index in 0..{len(self.states) - 1}, got {k}")
        total, cleaned = self.gmap.reachable_tiles, self.clean_tiles(k)
        label = (f"{self.gmap.name}  step {k}/{len(self.states) - 1}  "
                 f"clean {cleaned}/{total} ({100 * cleaned / total:.0f}%)")
        frame = _gif_frame(self._base, self._first, k, self.states, self._sprites, label)
        frame.putpalette(self._palette)
        return frame
