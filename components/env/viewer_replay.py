"""An interactive replay of an episode in a notebook: play button, step slider, counters.

:func:`episode_replay` returns an ipywidgets box (``pip install ipywidgets``; the project's
``notebooks`` extra has it) that shows the room after any step of a path, with the
step's counters: distance, rotations, collisions and coverage so far. The frames are the
GIF's (:class:`~components.env.viewer_image.EpisodeFrames`), drawn when first shown.

Example:
    >>> from components.env.viewer_replay import episode_replay
    >>> episode_replay(gmap, doc["planners"][0]["path"])  # doctest: +SKIP
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from components.env.constants import TILE_SIZE_M, turn_units
from components.env.maps.grid_map import GridMap
from components.env.viewer_image import EpisodeFrames
from components.env.viewer_text import State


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


def episode_replay(gmap: GridMap, path: Sequence[State], *, fps: int = 8, cell: int | None = None) -> Any:
    """A widget replaying ``path`` on ``gmap``: a play button and a slider over its steps.

    Args:
        gmap: the room.
        path: ``(row, col, heading)`` states, start first (e.g. a ``results.json`` path).
        fps: steps a second while playing.
        cell: pixels a tile (default: the room fits in about 480 pixels).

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
    frames = EpisodeFrames(gmap, path, cell)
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
