"""Viewers for the cleaning world: terminal text, Fig. 11-style PNG panels, episode GIFs.

Everything takes coordinates as ``(row, col)``, row 0 at the top, and a *path* as a
sequence of ``(row, col, heading)`` states, the start state first and one entry per step
(``len(path) == steps + 1``). Bad input raises ``ValueError`` saying what was expected.

- :func:`render_text`: a grid as text with rulers and a legend (``viewer_text``).
- :func:`grid_after_path`: the int8 tile grid after following a path (``viewer_text``).
- :func:`render_path_png`: one picture of the room after a path (``viewer_image``).
- :func:`render_episode_gif`: an animated GIF of an episode (``viewer_replay``).
- :class:`~components.evaluation.watch_window.WatchWindow`: a live Tk window (``task=watch``;
  it plays a planner step by step, so it lives with the evaluation, and needs a display).

Example:
    >>> from components.env.viewer import grid_after_path, render_text
    >>> print(render_text(grid_after_path(gmap, path), path=path))  # doctest: +SKIP
"""

from __future__ import annotations

from components.env.viewer_image import COLORS, PngLayout, png_layout, render_path_png
from components.env.viewer_replay import render_episode_gif
from components.env.viewer_text import (
    ROBOT_ASCII,
    ROBOT_UNICODE,
    TILES_ASCII,
    TILES_UNICODE,
    check_grid,
    check_path,
    grid_after_path,
    render_text,
)

__all__ = [
    "COLORS",
    "ROBOT_ASCII",
    "ROBOT_UNICODE",
    "TILES_ASCII",
    "TILES_UNICODE",
    "PngLayout",
    "check_grid",
    "check_path",
    "grid_after_path",
    "png_layout",
    "render_episode_gif",
    "render_path_png",
    "render_text",
]
