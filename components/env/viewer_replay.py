"""An episode animated: its frames, an animated GIF, and an interactive replay in a notebook.

:class:`EpisodeFrames` draws the room after any state of a path straight into a palette
image with numpy and Pillow, so long episodes render in about a second;
:func:`render_episode_gif` writes them as a GIF. :func:`episode_replay` returns an
ipywidgets box (``pip install ipywidgets``; the project's ``notebooks`` extra has it) that
shows the same frames, drawn when first shown, with the step's counters: distance,
rotations, collisions and coverage so far. With a range sensor the frames draw the tiles
not seen yet in fog and outline the sensor's range (``docs/sensor.md``).

Example:
    >>> from components.env.viewer_replay import episode_replay
    >>> episode_replay(gmap, doc["planners"][0]["path"])  # doctest: +SKIP
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.colors import to_rgb
from PIL import Image, ImageDraw, ImageFont

from components.env.constants import CLEAN, DELTAS, DIRTY, OBSTACLE, TILE_SIZE_M, UNKNOWN, turn_units
from components.env.maps.grid_map import GridMap
from components.env.sensor.replay import footprint_outline, known_along_path
from components.env.viewer_image import _CIRCLE, _UNREACHABLE, _UNSEEN, COLORS, _tile_codes
from components.env.viewer_text import State, _check_gmap, check_path


_GIF_KEYS = ("bg", "dirty_bg", "dirty", "clean_bg", "clean", "obstacle", "unreachable", "hatch",
             "grid", "robot", "dot", "text", "trail", "start", "unknown", "footprint")
_IX = {k: i for i, k in enumerate(_GIF_KEYS)}
_HEADER = 18  # pixels of the text strip above the map
_TAIL = 8  # moves of trail drawn behind the robot


def _gif_palette() -> list[int]:
    rgb = [int(round(255 * v)) for k in _GIF_KEYS for v in to_rgb(COLORS[k])]
    return rgb + [0] * (768 - len(rgb))


def _sprites(cell: int) -> np.ndarray:
    """Palette-index tiles ``[5, cell, cell]`` for dirty, clean, obstacle, unreachable, unseen."""
    yy, xx = np.mgrid[0:cell, 0:cell] + 0.5
    disc = (yy - cell / 2) ** 2 + (xx - cell / 2) ** 2 <= (_CIRCLE * cell / 2) ** 2
    out = np.empty((5, cell, cell), dtype=np.uint8)
    for code, bg, fg in ((DIRTY, "dirty_bg", "dirty"), (CLEAN, "clean_bg", "clean")):
        out[code] = np.where(disc, _IX[fg], _IX[bg])
    out[OBSTACLE] = _IX["obstacle"]
    stripes = ((yy + xx).astype(int) % 6) < 2
    out[_UNREACHABLE] = np.where(stripes, _IX["hatch"], _IX["unreachable"])
    out[_UNSEEN] = _IX["unknown"]
    if cell >= 8:
        for code in (DIRTY, CLEAN, _UNREACHABLE, _UNSEEN):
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
               label: str, unseen: np.ndarray | None = None, outline: list | None = None) -> Image.Image:
    h, w = base.shape
    cell = sprites.shape[1]
    codes = np.where(first <= k, CLEAN, base)
    if unseen is not None:
        codes = np.where(unseen, _UNSEEN, codes)
    tiles = sprites[codes].transpose(0, 2, 1, 3).reshape(h * cell, w * cell)
    arr = np.full((_HEADER + h * cell, w * cell), _IX["bg"], dtype=np.uint8)
    arr[_HEADER:] = tiles
    img = Image.frombytes("P", (arr.shape[1], arr.shape[0]), arr.tobytes())
    draw = ImageDraw.Draw(img)
    draw.text((3, 3), label, fill=_IX["text"], font=ImageFont.load_default())

    def centre(state: np.ndarray) -> tuple[float, float]:
        return (state[1] + 0.5) * cell, _HEADER + (state[0] + 0.5) * cell

    for (x0, y0), (x1, y1) in outline or ():
        draw.line(((x0 * cell, _HEADER + y0 * cell), (x1 * cell, _HEADER + y1 * cell)), fill=_IX["footprint"],
                  width=max(1, cell // 10))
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
                       max_frames: int = 300, sensor_radius: int | None = None, sensor_metric: str = "lidar") -> Path:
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
        sensor_radius, sensor_metric: the episode's range sensor (None: the full map): each
            frame draws the tiles not seen yet in fog and outlines the sensor's range.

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
    episode = EpisodeFrames(gmap, path, sensor_radius=sensor_radius, sensor_metric=sensor_metric)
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
    clean, the robot with a short trail, and a text line with the step and the coverage;
    with a range sensor, the tiles not seen yet in fog and the sensor's range outlined.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first.
        cell: pixels a tile (default: the room fits in about 480 pixels).
        sensor_radius, sensor_metric: the episode's range sensor (None: the full map).

    Raises:
        TypeError: ``gmap`` is not a GridMap.
        ValueError: a bad path.
    """

    def __init__(self, gmap: GridMap, path: Sequence[State], cell: int | None = None,
                 sensor_radius: int | None = None, sensor_metric: str = "lidar") -> None:
        _check_gmap(gmap)
        self.gmap = gmap
        self.states = check_path(path, gmap.obstacles)
        self.sensor = None if sensor_radius is None else (int(sensor_radius), sensor_metric)
        #: The known map after each state (None without a sensor).
        self.known = None if self.sensor is None else known_along_path(gmap, self.states.tolist(), *self.sensor)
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
        unseen = outline = None
        if self.sensor is not None:
            unseen = self.known[k] == UNKNOWN
            outline = footprint_outline((int(self.states[k, 0]), int(self.states[k, 1])), *self.sensor,
                                        self.gmap.shape)
            label += f"  seen {int((~unseen).sum())}/{unseen.size}"
        frame = _gif_frame(self._base, self._first, k, self.states, self._sprites, label, unseen, outline)
        frame.putpalette(self._palette)
        return frame


@dataclass(frozen=True)
class PathCounters:
    """Running counters along a path, one entry a state (entry 0: the start, all zero).

    Attributes:
        distance_m: metres moved (0.5 straight, 0.5 * sqrt(2) diagonal, 0 blocked).
        rotations: 45-degree turn units.
        collisions: steps that did not move (into an obstacle or the wall).
        clean_tiles: reachable tiles clean (the start tile counts).
    """

    distance_m: np.ndarray
    rotations: np.ndarray
    collisions: np.ndarray
    clean_tiles: np.ndarray


def path_counters(frames: EpisodeFrames) -> PathCounters:
    """The running counters of ``frames``' path, by the step rules (the env's reports, rebuilt)."""
    s = frames.states
    moves = np.abs(np.diff(s[:, :2], axis=0))
    stayed = moves.sum(axis=1) == 0
    step_m = np.where(stayed, 0.0, np.where(moves.sum(axis=1) == 2, np.sqrt(2.0), 1.0) * TILE_SIZE_M)
    turns = np.array([turn_units(int(a), int(b)) for a, b in zip(s[:-1, 2], s[1:, 2])], dtype=np.int64)
    zero = lambda a: np.concatenate([[0], np.cumsum(a)])  # noqa: E731
    clean = np.array([frames.clean_tiles(k) for k in range(len(frames))], dtype=np.int64)
    return PathCounters(zero(step_m), zero(turns), zero(stayed.astype(np.int64)), clean)


def _png(image: Any) -> bytes:
    buf = io.BytesIO()
    image.convert("RGB").save(buf, format="PNG")
    return buf.getvalue()


def episode_replay(gmap: GridMap, path: Sequence[State], *, fps: int = 8, cell: int | None = None,
                   sensor_radius: int | None = None, sensor_metric: str = "lidar") -> Any:
    """A widget replaying ``path`` on ``gmap``: a play button and a slider over its steps.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first (e.g. a ``results.json`` path).
        fps: steps a second while playing.
        cell: pixels a tile (default: the room fits in about 480 pixels).
        sensor_radius, sensor_metric: the episode's range sensor (None: the full map).

    Returns:
        An ``ipywidgets.VBox``; its ``.slider`` moves it from code.

    Raises:
        ImportError: ipywidgets is not installed (the message says how to get it).
        ValueError: a bad path or ``fps`` < 1.
    """
    try:
        import ipywidgets as widgets
    except ImportError as err:
        raise ImportError("episode_replay needs ipywidgets: pip install ipywidgets "
                          "(or the project's extra: pip install -e '.[notebooks]')") from err
    if isinstance(fps, bool) or not isinstance(fps, int) or fps < 1:
        raise ValueError(f"fps: expected a positive integer, got {fps!r}")
    frames = EpisodeFrames(gmap, path, cell, sensor_radius=sensor_radius, sensor_metric=sensor_metric)
    counters = path_counters(frames)
    last = len(frames) - 1
    play = widgets.Play(value=0, min=0, max=last, step=1, interval=max(1, 1000 // fps), description="play")
    slider = widgets.IntSlider(value=0, min=0, max=last, step=1, description="step",
                               layout=widgets.Layout(width="420px"))
    widgets.jslink((play, "value"), (slider, "value"))
    image = widgets.Image(format="png", value=_png(frames[0]))
    label = widgets.Label()
    cache: dict[int, bytes] = {0: image.value}

    def show(k: int) -> None:
        if k not in cache:
            cache[k] = _png(frames[k])
        image.value = cache[k]
        label.value = (f"step {k}/{last}   distance {counters.distance_m[k]:.1f} m   rotations "
                       f"{counters.rotations[k]}   collisions {counters.collisions[k]}   coverage "
                       f"{counters.clean_tiles[k]}/{gmap.reachable_tiles} "
                       f"({100 * counters.clean_tiles[k] / gmap.reachable_tiles:.1f}%)")

    slider.observe(lambda change: show(int(change["new"])), names="value")
    show(0)
    box = widgets.VBox([widgets.HBox([play, slider]), image, label])
    box.slider, box.frames, box.counters = slider, frames, counters
    return box
