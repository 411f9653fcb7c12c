"""A live Tkinter window: watch a planner or a policy clean a room, step by step.

The paper's simulator was a Tkinter window; this is the same idea on the project's env.
The window shows dirty tiles (yellow circles), clean tiles (blue circles), obstacles
(black), free tiles the start cannot reach (grey), the robot (a red square with a white
dot on its heading side) and counters for steps, distance, rotations, collisions and
coverage. Colours are the PNG and GIF pictures' (:data:`components.env.viewer_image.COLORS`).
With a range sensor (``env.sensor.radius``) tiles the robot has not seen yet are slate fog
and a teal outline follows the sensor's range around the robot.

Keys: ``space`` pause / run, ``n`` or ``Right`` one step (pauses), ``+`` / ``-`` faster /
slower, ``r`` restart, ``s`` save a screenshot, ``q`` or ``Escape`` close.

The window draws into one canvas with a fixed layout (:func:`tk_layout`), so a screenshot
of it (:meth:`WatchWindow.screenshot`) can be read tile by tile.

The window plays any *source* with ``reset()``, ``step()`` and ``frame`` (a
:class:`~components.evaluation.live.LiveFrame`), normally a
:class:`~components.evaluation.live.LiveEpisode`.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from components.env.constants import CLEAN, DELTAS, DIRTY, OBSTACLE, UNKNOWN
from components.env.sensor.replay import footprint_outline
from components.env.viewer_image import COLORS, PngLayout

if TYPE_CHECKING:
    from components.evaluation.live import LiveFrame

#: Speeds, in steps per second, that ``+`` and ``-`` move between.
SPEEDS: tuple[int, ...] = (1, 2, 4, 8, 15, 30, 60, 120, 240, 480, 960)
KEYS_HELP = "space pause/run   n step   + - speed   r restart   s screenshot   q quit"
_FRAME_MS = 16  # shortest timer tick; faster speeds take several steps a tick
_CIRCLE = 0.62  # circle diameter, in tiles
_ROBOT = 0.72  # robot square side, in tiles


class DisplayUnavailable(RuntimeError):
    """No window can be opened: no display, or no Tk in this Python."""


class Source(Protocol):
    """What the window plays: normally a :class:`~components.evaluation.live.LiveEpisode`."""

    frame: LiveFrame

    def reset(self) -> LiveFrame: ...

    def step(self) -> LiveFrame: ...


def tk_layout(shape: tuple[int, int], cell: int | None = None) -> PngLayout:
    """The canvas layout for a map of ``shape``: counters on top, keys below the map.

    The same geometry type as the PNG pictures' (:class:`~components.env.viewer_image.PngLayout`).

    Args:
        shape: ``(H, W)`` of the map.
        cell: pixels per tile; default ``clip(640 // max(H, W), 8, 64)``.

    Raises:
        ValueError: a bad shape or a cell under 4 pixels.
    """
    h, w = (int(v) for v in shape)
    if h < 1 or w < 1:
        raise ValueError(f"shape: expected (H, W) with H, W >= 1, got {shape!r}")
    cell = int(np.clip(640 // max(h, w), 8, 64)) if cell is None else int(cell)
    if cell < 4:
        raise ValueError(f"cell: expected at least 4 pixels a tile, got {cell}")
    top, bottom, margin = 52, 26, 10
    width = max(w * cell + 2 * margin, 520)
    left = (width - w * cell) // 2
    return PngLayout(width=width, height=top + h * cell + bottom, cell=cell, left=left, top=top)


def open_root(screen: str | None = None) -> Any:
    """A Tk root window on ``screen`` (default: ``$DISPLAY``).

    Raises:
        DisplayUnavailable: no tkinter, no display set, or a display that cannot be opened.
    """
    try:
        import tkinter
    except ImportError as err:  # a Python built without Tk
        raise DisplayUnavailable(f"task=watch needs tkinter, which this Python lacks ({err}); "
                                 "on Debian/Ubuntu: apt-get install python3-tk") from err
    if screen is None and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
        raise DisplayUnavailable("task=watch needs a display, and DISPLAY is not set: run it on a desktop, "
                                 "over ssh -X, or under xvfb-run; task=evaluate writes pictures instead")
    try:
        return tkinter.Tk(screenName=screen, className="cleaning-robot")
    except tkinter.TclError as err:
        raise DisplayUnavailable(f"task=watch cannot open a window on display "
                                 f"{screen or os.environ.get('DISPLAY')!r}: {err}") from err


def status_lines(frame: LiveFrame, fps: int, paused: bool, max_steps: int | None = None) -> tuple[str, str]:
    """The two counter lines drawn above the map."""
    cap = f"/{max_steps}" if max_steps else ""
    if frame.terminated:
        state = f"cleaned all in {frame.step} steps"
    elif frame.truncated:
        state = f"capped at {frame.step} steps"
    else:
        state = "paused" if paused else f"running, {fps} steps/s"
    first = f"{frame.gmap.name}   episode {frame.episode}   step {frame.step}{cap}   {state}"
    second = (f"distance {frame.distance_m:.1f} m   rotations {frame.rotations}   collisions {frame.collisions}"
              f"   coverage {frame.clean_tiles}/{frame.reachable_tiles} ({100 * frame.coverage:.1f}%)")
    return first, second


class WatchWindow:
    """The live window over a :class:`Source`; :meth:`run` shows it until it is closed.

    Args:
        source: what to play (``reset()``, ``step()``, ``frame``).
        root: a Tk root (see :func:`open_root`).
        fps: starting speed in steps per second (the nearest of :data:`SPEEDS`).
        cell: pixels per tile (default: see :func:`tk_layout`).
        max_steps: the episode cap, shown beside the step counter.
        stop_after: pause once this many steps are taken (then ``screenshot``, if set).
        screenshot: a PNG file: written when paused at ``stop_after`` or at the episode's
            end, after which the window closes (for scripts and tests).
        paused: start paused.
    """

    def __init__(self, source: Source, root: Any, *, fps: int = 8, cell: int | None = None,
                 max_steps: int | None = None, stop_after: int | None = None,
                 screenshot: str | Path | None = None, paused: bool = False) -> None:
        import tkinter

        self.source, self.root, self.max_steps = source, root, max_steps
        self.stop_after = stop_after
        self.shot_path = None if screenshot is None else Path(screenshot)
        self.speed = int(np.argmin([abs(s - fps) for s in SPEEDS]))
        self.paused = bool(paused)
        self.closed = False
        self._timer: str | None = None
        frame = source.frame
        self.layout = tk_layout(frame.gmap.shape, cell)
        lay = self.layout
        root.title(f"cleaning robot: {frame.gmap.name}")
        root.resizable(False, False)
        self.canvas = tkinter.Canvas(root, width=lay.width, height=lay.height, bg=COLORS["bg"],
                                     highlightthickness=0, borderwidth=0)
        self.canvas.pack()
        self._build_items(frame)
        self._bind_keys()
        root.protocol("WM_DELETE_WINDOW", self.close)
        self.draw(frame)

    @property
    def fps(self) -> int:
        return SPEEDS[self.speed]

    # ----------------------------------------------------------------- drawing
    def _build_items(self, frame: LiveFrame) -> None:
        c, lay = self.canvas, self.layout
        h, w = frame.gmap.shape
        self._bg = np.empty((h, w), dtype=object)
        self._disc = np.empty((h, w), dtype=object)
        pad = (1 - _CIRCLE) * lay.cell / 2
        for r in range(h):
            for col in range(w):
                x0, y0, x1, y1 = lay.tile_box(r, col)
                self._bg[r, col] = c.create_rectangle(x0, y0, x1, y1, outline=COLORS["grid"], width=1)
                self._disc[r, col] = c.create_oval(x0 + pad, y0 + pad, x1 - pad, y1 - pad, outline="")
        self._robot = c.create_rectangle(0, 0, 0, 0, fill=COLORS["robot"], outline="white")
        self._dot = c.create_oval(0, 0, 0, 0, fill=COLORS["dot"], outline="")
        self._text = [c.create_text(lay.width // 2, y, text="", fill=COLORS["text"], font=("TkDefaultFont", 10))
                      for y in (14, 34)]
        c.create_text(lay.width // 2, lay.height - 13, text=KEYS_HELP, fill="#606060", font=("TkDefaultFont", 9))
        self._shown = np.full((h, w), -1, dtype=np.int16)

    def _tile_colours(self, code: int, free: bool) -> tuple[str, str]:
        if code == UNKNOWN:
            return COLORS["unknown"], ""
        if code == DIRTY:
            return COLORS["dirty_bg"], COLORS["dirty"]
        if code == CLEAN:
            return COLORS["clean_bg"], COLORS["clean"]
        return (COLORS["unreachable"] if free else COLORS["obstacle"]), ""

    def draw(self, frame: LiveFrame) -> None:
        """Redraw what changed since the last frame, the robot and the counters."""
        c, lay = self.canvas, self.layout
        obstacles = frame.gmap.obstacles
        grid = frame.grid if frame.known is None else np.where(frame.known == UNKNOWN, UNKNOWN, frame.grid)
        codes = grid.astype(np.int16) + 4 * (~obstacles & (grid == OBSTACLE))
        for r, col in np.argwhere(codes != self._shown):
            bg, fg = self._tile_colours(int(grid[r, col]), not obstacles[r, col])
            c.itemconfigure(self._bg[r, col], fill=bg)
            c.itemconfigure(self._disc[r, col], fill=fg, state="normal" if fg else "hidden")
        self._shown = codes
        c.delete("footprint")
        if frame.sensor is not None:  # the sensor's range around the robot
            for (x0, y0), (x1, y1) in footprint_outline(frame.position, *frame.sensor, frame.gmap.shape):
                c.create_line(lay.left + x0 * lay.cell, lay.top + y0 * lay.cell, lay.left + x1 * lay.cell,
                              lay.top + y1 * lay.cell, fill=COLORS["footprint"], width=2, tags="footprint")
            c.tag_raise(self._robot)
            c.tag_raise(self._dot)
        (r, col), half = frame.position, _ROBOT * lay.cell / 2
        x, y = lay.tile_centre(r, col)
        c.coords(self._robot, x - half, y - half, x + half, y + half)
        dr, dc = DELTAS[frame.heading]
        dx, dy, rad = x + 0.22 * lay.cell * dc, y + 0.22 * lay.cell * dr, max(1.5, 0.11 * lay.cell)
        c.coords(self._dot, dx - rad, dy - rad, dx + rad, dy + rad)
        for item, line in zip(self._text, status_lines(frame, self.fps, self.paused, self.max_steps)):
            c.itemconfigure(item, text=line)

    # ----------------------------------------------------------------- control
    def _bind_keys(self) -> None:
        keys: dict[str, Callable[[], None]] = {
            "<space>": self.toggle_pause, "n": self.step_once, "<Right>": self.step_once,
            "+": self.faster, "=": self.faster, "<KP_Add>": self.faster,
            "-": self.slower, "<KP_Subtract>": self.slower, "r": self.restart,
            "s": lambda: self.screenshot(), "q": self.close, "<Escape>": self.close,
        }
        for key, action in keys.items():
            self.root.bind(key, lambda _event, act=action: act())

    def toggle_pause(self) -> None:
        self.paused = not self.paused
        self.draw(self.source.frame)
        self._schedule()

    def step_once(self) -> None:
        """One step, and stay paused."""
        self.paused = True
        self.draw(self.source.step())

    def faster(self) -> None:
        self.speed = min(self.speed + 1, len(SPEEDS) - 1)
        self.draw(self.source.frame)

    def slower(self) -> None:
        self.speed = max(self.speed - 1, 0)
        self.draw(self.source.frame)

    def restart(self) -> None:
        """A new episode from the start (the same room)."""
        self.draw(self.source.reset())
        self._schedule()

    def _schedule(self) -> None:
        if self._timer is not None:
            self.root.after_cancel(self._timer)
            self._timer = None
        if not self.paused and not self.closed:
            self._timer = self.root.after(max(_FRAME_MS, 1000 // self.fps), self._tick)

    def _tick(self) -> None:
        self._timer = None
        frame = self.source.frame
        for _ in range(max(1, round(self.fps * _FRAME_MS / 1000))):
            if frame.done or (self.stop_after is not None and frame.step >= self.stop_after):
                break
            frame = self.source.step()
        finished = frame.done or (self.stop_after is not None and frame.step >= self.stop_after)
        self.paused = self.paused or finished
        self.draw(frame)
        if finished and self.shot_path is not None:
            self.root.after(50, self._shoot_and_close)
            return
        self._schedule()

    def _shoot_and_close(self) -> None:
        self.screenshot(self.shot_path)
        self.close()

    def screenshot(self, path: str | Path | None = None) -> Path:
        """Grab the canvas from the screen into a PNG (default: ``watch-<map>-<step>.png``)."""
        from PIL import ImageGrab

        self.root.update()
        frame = self.source.frame
        out = Path(path) if path is not None else Path(f"watch-{frame.gmap.name}-e{frame.episode}-{frame.step}.png")
        x, y = self.canvas.winfo_rootx(), self.canvas.winfo_rooty()
        lay = self.layout
        screen = self.root.winfo_screen() if sys.platform.startswith("linux") else None  # X11 only
        image = ImageGrab.grab(bbox=(x, y, x + lay.width, y + lay.height), xdisplay=screen)
        out.parent.mkdir(parents=True, exist_ok=True)
        image.convert("RGB").save(out)
        print(f"watch: screenshot {out}", flush=True)
        return out

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self._timer is not None:
            self.root.after_cancel(self._timer)
        self.root.destroy()

    def run(self) -> LiveFrame:
        """Show the window and play until it is closed; the last frame."""
        self._schedule()
        self.root.mainloop()
        return self.source.frame
