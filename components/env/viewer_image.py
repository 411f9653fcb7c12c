"""Pictures of an episode: a Fig. 11-style PNG panel (the GIF and its frames: ``viewer_replay``).

Colours follow the paper (Fig. 2, Fig. 11): dirty tiles are yellow circles on a light
background, clean tiles blue circles, obstacles black; free tiles the start cannot reach
are grey and hatched. The robot is a red square with a white dot on its heading side.
``x`` is the column, ``y`` the row, row 0 at the top.

With a range sensor (``sensor_radius``, ``docs/sensor.md``) tiles the robot has not seen
yet are drawn in slate fog, whatever they hold, and a teal outline marks the tiles the
sensor reaches from the robot's pose (the known map is replayed from the path:
:func:`~components.env.sensor.replay.known_along_path`).

The PNG has a fixed pixel layout (see :func:`png_layout`), so a tile's pixels can be
found without reading the axes back.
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

from components.env.constants import CLEAN, DELTAS, DIRTY, OBSTACLE, UNKNOWN  # noqa: E402
from components.env.maps.grid_map import GridMap  # noqa: E402
from components.env.sensor.replay import footprint_outline, known_along_path  # noqa: E402
from components.env.viewer_text import State, _check_gmap, check_path, grid_after_path  # noqa: E402

#: Tile colours (hex) shared by the PNG and the GIF.
COLORS: dict[str, str] = {
    "dirty_bg": "#fbf5dc", "dirty": "#f2c200", "clean_bg": "#dce8f8", "clean": "#2e6bd1",
    "obstacle": "#141414", "unreachable": "#a8a8a8", "hatch": "#6e6e6e", "grid": "#c9c4b4",
    "robot": "#d62020", "dot": "#ffffff", "start": "#1e9e4a", "text": "#202020", "bg": "#ffffff",
    "trail": "#c2185b", "unknown": "#8a96a3", "footprint": "#00a3a3",
}
PATH_CMAP = LinearSegmentedColormap.from_list("path", ["#ff9a1f", "#e0245e", "#5b0a91"])
DPI = 100
_CIRCLE = 0.62  # circle diameter, in tiles
_UNREACHABLE = 3  # pseudo tile code for free tiles the start cannot reach
_UNSEEN = 4  # pseudo tile code for tiles the range sensor has not shown yet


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
    palette = np.array([to_rgb(COLORS[k]) for k in ("dirty_bg", "clean_bg", "obstacle", "unreachable", "unknown")])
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


def _draw_footprint(ax: plt.Axes, state: Sequence[int], sensor: tuple[int, str], shape: tuple[int, int],
                    cell: int) -> None:
    edges = footprint_outline((int(state[0]), int(state[1])), *sensor, shape)
    segs = [[(x0 - 0.5, y0 - 0.5), (x1 - 0.5, y1 - 0.5)] for (x0, y0), (x1, y1) in edges]
    ax.add_collection(LineCollection(segs, colors=COLORS["footprint"], linewidths=max(1.0, 0.06 * cell * 72 / DPI),
                                     zorder=3.8))


def _draw_robot(ax: plt.Axes, state: Sequence[int], face: str, size: float = 0.7) -> None:
    r, c, hd = (int(v) for v in state)
    ax.add_patch(Rectangle((c - size / 2, r - size / 2), size, size, facecolor=face,
                           edgecolor="white", lw=0.8, zorder=4))
    dr, dc = DELTAS[hd]
    ax.add_patch(plt.Circle((c + 0.22 * dc, r + 0.22 * dr), 0.1, color=COLORS["dot"], zorder=5))


def _legend(fig: plt.Figure, lay: PngLayout, shape: tuple[int, int], has_unreachable: bool,
            sensor: bool = False) -> None:
    handles = [Patch(facecolor=COLORS["dirty"], label="dirty"), Patch(facecolor=COLORS["clean"], label="clean"),
               Patch(facecolor=COLORS["obstacle"], label="obstacle")]
    if has_unreachable:
        handles.append(Patch(facecolor=COLORS["unreachable"], hatch="///", label="unreachable"))
    if sensor:
        handles += [Patch(facecolor=COLORS["unknown"], label="never seen"),
                    Line2D([], [], color=COLORS["footprint"], lw=2, label="sensor range")]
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
                    metrics: Mapping[str, object] | None = None, sensor_radius: int | None = None,
                    sensor_metric: str = "lidar") -> Path:
    """Draw the room after ``path`` as one Fig. 11-style panel and save it as a PNG.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first.
        out: file to write (parent folders are created).
        title: title line; defaults to ``"<name> (HxW)"``.
        metrics: optional small text line, e.g. ``{"steps": 412, "distance_m": 201.0}``.
        sensor_radius, sensor_metric: the episode's range sensor (None: the full map):
            tiles never seen are drawn in fog, the sensor's range around the last pose outlined.

    Returns:
        The path of the written file. Its layout is ``png_layout(gmap.shape, True, bool(metrics))``.

    Raises:
        TypeError: ``gmap`` is not a GridMap.
        ValueError: a bad path (see :func:`~components.env.viewer_text.check_path`).
    """
    _check_gmap(gmap)
    states = check_path(path, gmap.obstacles)
    codes = _tile_codes(gmap, states)
    sensor = None if sensor_radius is None else (int(sensor_radius), sensor_metric)
    if sensor is not None:
        codes[known_along_path(gmap, states.tolist(), *sensor)[-1] == UNKNOWN] = _UNSEEN
    lay = png_layout(gmap.shape, True, bool(metrics))
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig = plt.figure(figsize=(lay.width / DPI, lay.height / DPI), dpi=DPI, facecolor=COLORS["bg"])
    try:
        ax = _setup_axes(fig, lay, gmap.shape)
        _draw_tiles(ax, codes)
        _draw_path(ax, states, lay.cell)
        if sensor is not None:
            _draw_footprint(ax, states[-1], sensor, gmap.shape, lay.cell)
        _draw_robot(ax, states[0], COLORS["start"], 0.56)
        _draw_robot(ax, states[-1], COLORS["robot"])
        _legend(fig, lay, gmap.shape, bool((codes == _UNREACHABLE).any()), sensor is not None)
        head = title if title is not None else f"{gmap.name} ({gmap.height}x{gmap.width})"
        fig.text(0.5, 1 - 6 / lay.height, head, ha="center", va="top", fontsize=11, color=COLORS["text"])
        if metrics:
            fig.text(0.5, 1 - 32 / lay.height, _format_metrics(metrics), ha="center", va="top",
                     fontsize=8, color=COLORS["text"])
        fig.savefig(out, dpi=DPI, format="png", facecolor=fig.get_facecolor())
    finally:
        plt.close(fig)
    return out
