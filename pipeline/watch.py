"""``task=watch``: the paper's simulator, live. A window shows a planner or policy cleaning.

``python -m pipeline.run task=watch env.map=living20 watch.planner=zigzag`` opens a Tk
window that plays one episode step by step (``watch.planner=policy
eval.checkpoint=FILE`` for a trained policy). Keys: space pause, n step, + / - speed,
r restart, s screenshot, q quit. Without a display it stops with one line (exit 2).

``watch.stop_after=N watch.screenshot=FILE`` pauses after N steps, writes the window's
picture to FILE and closes: a scripted look (and what the tests check pixel by pixel).
"""

from __future__ import annotations

import logging
from typing import Any

from components.evaluation.live import LiveEpisode
from components.evaluation.watch_window import DisplayUnavailable, WatchWindow, open_root
from pipeline.build import base_env
from pipeline.settings.errors import ConfigError
from pipeline.settings.evaluate import episode_cap
from pipeline.settings.load import Settings

log = logging.getLogger(__name__)


def watch_task(settings: Settings) -> dict[str, Any]:
    """The ``task=watch`` entry point (``pipeline/conf/task/watch.yaml``): the last frame's counters."""
    w, name = settings.watch, settings.watch.planner
    try:
        root = open_root()
    except DisplayUnavailable as err:
        raise ConfigError(str(err)) from err
    try:
        gmap = settings.room or settings.env.room()
        planner = settings.planners.build([name])[name]
        max_steps = episode_cap(settings.eval, settings.env, gmap)
        env = base_env(settings.env, gmap, n_envs=1, max_steps=max_steps, seed=settings.seed)
        window = WatchWindow(LiveEpisode(planner, env), root, fps=w.fps, cell=w.cell, max_steps=max_steps,
                             stop_after=w.stop_after, screenshot=w.screenshot, paused=w.paused)
    except BaseException:
        root.destroy()
        raise
    log.info("watch %s on %s (cap %d steps)", name, gmap.name, max_steps)
    frame = window.run()
    result = {"map": gmap.name, "planner": name, "episode": frame.episode, "steps": frame.step,
              "distance_m": round(frame.distance_m, 3), "rotations": frame.rotations,
              "collisions": frame.collisions, "coverage": frame.coverage, "clean_tiles": frame.clean_tiles,
              "cleaned_all": frame.terminated}
    print("watch: " + "  ".join(f"{k}={v}" for k, v in result.items()), flush=True)
    return result
