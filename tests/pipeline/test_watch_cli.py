"""``python -m pipeline.run task=watch``: a live window, read back from a screenshot under Xvfb."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from matplotlib.colors import to_rgb
from PIL import Image

from cli_inprocess import run_cli
from components.env.env import CleaningEnv
from components.env.maps.loader import load_map
from components.env.viewer_image import COLORS
from components.evaluation.watch_window import tk_layout
from components.evaluation.runner import run_episodes
from components.planners.zigzag import ZigzagPlanner
from pipeline.settings.errors import ConfigError
from pipeline.run import run_task

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "pipeline" / "conf"
# 5x6, not square; (4, 0) is free but walled in (never cleanable, drawn grey).
ROOM = ".....#\n..#...\n......\n##.###\n.#....\n"
STEPS = 9


def _rgb(name: str) -> tuple[int, int, int]:
    return tuple(round(255 * v) for v in to_rgb(COLORS[name]))


def _cli(tmp_path: Path, *overrides: str, display: str | None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    if display is not None:
        env["DISPLAY"] = display
    return subprocess.run([sys.executable, "-m", "pipeline.run", "task=watch", f"hydra.run.dir={tmp_path / 'run'}",
                           *overrides], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)


def test_cli__screenshot_shows_the_robot_and_the_clean_tiles_after_n_steps(tmp_path, xvfb_display):
    room = tmp_path / "room.txt"
    room.write_text(ROOM)
    shot = tmp_path / "shot.png"
    proc = _cli(tmp_path, f"env.map={room}", "watch.planner=zigzag", f"watch.stop_after={STEPS}",
                f"watch.screenshot={shot}", "watch.fps=960", display=xvfb_display)
    assert proc.returncode == 0, proc.stderr
    gmap = load_map(str(room))
    _, path = run_episodes(ZigzagPlanner(), CleaningEnv(gmap, 1, max_steps=500))
    robot = tuple(path[STEPS][:2])
    visited = {(r, c) for r, c, _ in path[: STEPS + 1]}
    assert f"steps={STEPS}" in proc.stdout and f"clean_tiles={len(visited)}" in proc.stdout

    pixels = np.asarray(Image.open(shot).convert("RGB"))
    lay = tk_layout(gmap.shape)
    assert pixels.shape == (lay.height, lay.width, 3)
    centre = lambda r, c: tuple(int(v) for v in pixels[lay.tile_centre(r, c)[::-1]])  # noqa: E731
    assert centre(*robot) == _rgb("robot")
    seen = {name: set() for name in ("clean", "dirty", "obstacle", "unreachable")}
    for r in range(gmap.height):
        for c in range(gmap.width):
            colour = centre(r, c)
            seen.update({n: tiles | {(r, c)} for n, tiles in seen.items() if colour == _rgb(n)})
    assert seen["clean"] | {robot} == visited  # the robot stands on a clean tile
    assert len(seen["clean"]) + 1 == len(visited)
    assert seen["dirty"] == {tuple(t) for t in np.argwhere(gmap.reachable)} - visited
    assert seen["unreachable"] == {(4, 0)}
    assert seen["obstacle"] == {tuple(t) for t in np.argwhere(gmap.obstacles)}


def test_cli__without_a_display_one_line_and_exit_2(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)  # in this process: the real argv handling and error report
    code, err = run_cli(["task=watch", f"hydra.run.dir={tmp_path / 'run'}", "env.map=empty5x5"], tmp_path)
    assert code == 2
    assert err.strip().count("\n") == 0 and "needs a display" in err, err


@pytest.mark.parametrize("override,message", [
    ("watch.planner=astar", "watch.planner: expected one of"),
    ("watch.fps=0", "watch.fps: expected a positive integer"),
    ("watch.stop_after=-3", "watch.stop_after: expected a positive integer"),
])
def test_watch__bad_settings_name_the_key(override, message):
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose(config_name="config", overrides=["task=watch", override])
    with pytest.raises(ConfigError, match=message):
        run_task(cfg)
