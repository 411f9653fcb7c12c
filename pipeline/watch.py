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

from omegaconf import DictConfig

from components.env.viewer_tk import DisplayUnavailable, WatchWindow, open_root
from pipeline.errors import ConfigError, positive_int

log = logging.getLogger(__name__)


def _optional_int(value: Any, key: str) -> int | None:
    return None if value is None else positive_int(value, key)


def watch_planner(cfg: DictConfig) -> str:
    """``watch.planner``, checked against the planner registry."""
    name, allowed = cfg.watch.planner, sorted(cfg.get("planners") or {})
    if not isinstance(name, str) or name not in allowed:
        raise ConfigError(f"watch.planner: expected one of {allowed}, got {name!r}")
    return name


def watch_task(cfg: DictConfig) -> dict[str, Any]:
    """The ``task=watch`` entry point (``pipeline/conf/task/watch.yaml``): the last frame's counters."""
    w = cfg.watch
    name = watch_planner(cfg)
    fps, cell = positive_int(w.fps, "watch.fps"), _optional_int(w.cell, "watch.cell")
    stop_after = _optional_int(w.stop_after, "watch.stop_after")
    try:
        root = open_root()  # before loading torch and the planners: without a display, say so at once
    except DisplayUnavailable as err:
        raise ConfigError(str(err)) from err
    from components.evaluation.live import LiveEpisode
    from pipeline.envs import make_base_env
    from pipeline.evaluate import build_planners, eval_map, eval_max_steps

    try:
        gmap = eval_map(cfg)
        planner = build_planners(cfg, [name])[name]
        max_steps = eval_max_steps(cfg, gmap)
        env = make_base_env(cfg.env, gmap, n_envs=1, max_steps=max_steps, seed=int(cfg.seed), device=str(cfg.device))
        live = LiveEpisode(planner, env)
        window = WatchWindow(live, root, fps=fps, cell=cell, max_steps=max_steps, stop_after=stop_after,
                             screenshot=w.screenshot, paused=bool(w.paused))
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
