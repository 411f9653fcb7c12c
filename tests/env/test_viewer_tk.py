"""The live Tk window: layout, counter lines, keys (under Xvfb), and no display in one error."""

from __future__ import annotations

import pytest

from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.env.viewer_image import COLORS
from components.evaluation.watch_window import SPEEDS, DisplayUnavailable, WatchWindow, open_root, status_lines, tk_layout
from components.evaluation.live import LiveEpisode
from components.planners.zigzag import ZigzagPlanner
from conftest import draw


@pytest.mark.parametrize("shape", [(3, 7), (24, 32), (40, 12)])
def test_layout__tiles_tile_the_map_area_inside_the_canvas(shape):
    lay = tk_layout(shape)
    h, w = shape
    x0, y0, _, _ = lay.tile_box(0, 0)
    _, _, x1, y1 = lay.tile_box(h - 1, w - 1)
    assert (x1 - x0, y1 - y0) == (w * lay.cell, h * lay.cell)
    assert 0 <= x0 and x1 <= lay.width and lay.top <= y0 and y1 <= lay.height
    assert lay.tile_box(1, 2)[:2] == (x0 + 2 * lay.cell, y0 + lay.cell)  # (row, col): col is x
    assert lay.tile_centre(0, 0) == (x0 + lay.cell // 2, y0 + lay.cell // 2)


def test_layout__refuses_tiny_cells():
    with pytest.raises(ValueError, match="cell: expected at least 4"):
        tk_layout((5, 5), cell=2)


def test_status_lines__counters_and_end_state():
    live = LiveEpisode(ZigzagPlanner(), CleaningEnv(load_room("empty5x5"), 1, max_steps=500))
    while not live.frame.done:
        live.step()
    first, second = status_lines(live.frame, 8, paused=True, max_steps=500)
    assert "empty5x5" in first and "step 24/500" in first and "cleaned all in 24 steps" in first
    assert "distance 12.0 m" in second and "coverage 25/25 (100.0%)" in second


def test_open_root__without_a_display_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    with pytest.raises(DisplayUnavailable, match="DISPLAY is not set.*xvfb-run"):
        open_root()


def _fill(window: WatchWindow, row: int, col: int) -> str:
    return window.canvas.itemcget(window._disc[row, col], "fill")


def test_window__keys_step_pause_change_speed_and_restart(xvfb_display):
    gmap = draw("......", "..#...", "......")
    live = LiveEpisode(ZigzagPlanner(), CleaningEnv(gmap, 1, max_steps=200))
    window = WatchWindow(live, open_root(xvfb_display), fps=8, paused=True)
    try:
        window.root.update()
        window.root.focus_force()  # key events go to the window with the focus
        key = lambda k: (window.root.event_generate(k), window.root.update())  # noqa: E731
        assert window.paused and live.frame.step == 0 and _fill(window, 0, 1) == COLORS["dirty"]
        key("<KeyPress-n>")
        key("<KeyPress-Right>")
        assert live.frame.step == 2 and window.paused
        assert _fill(window, 0, 1) == COLORS["clean"] and _fill(window, 0, 3) == COLORS["dirty"]
        assert window.canvas.coords(window._robot)[0] > window.layout.tile_box(0, 2)[0]  # the robot is at (0, 2)
        speed = window.fps
        key("<KeyPress-plus>")
        assert window.fps == SPEEDS[SPEEDS.index(speed) + 1]
        key("<KeyPress-minus>")
        key("<KeyPress-minus>")
        assert window.fps == SPEEDS[SPEEDS.index(speed) - 1]
        key("<KeyPress-space>")
        assert not window.paused
        for _ in range(60):
            window.root.update()
            if live.frame.step > 2:
                break
            window.root.after(30)
        assert live.frame.step > 2  # running on the timer
        key("<KeyPress-r>")
        assert live.frame.step == 0 and live.frame.episode == 2 and _fill(window, 0, 1) == COLORS["dirty"]
        key("<KeyPress-q>")
        assert window.closed
    finally:
        window.close()
