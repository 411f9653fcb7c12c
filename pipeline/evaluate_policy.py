"""Zero-shot evaluation of a freshly trained policy beside the classical planners."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from components.env.maps.loader import load_map
from components.env.viewer import render_episode_gif
from components.evaluation.report import write_pictures
from components.tracking.mlflow_run import TrackedRun
from pipeline.evaluate import build_planners, eval_max_steps, evaluate_map

log = logging.getLogger(__name__)
#: Per-planner numbers logged to MLflow as ``eval/<map>/<planner>/<metric>``.
LOGGED = ("cleaned_all", "coverage", "steps", "distance_m", "rotations", "collisions", "revisits")


def evaluate_trained(cfg: DictConfig, checkpoint: Path, out_dir: Path,
                     tracker: TrackedRun | None = None) -> list[dict[str, Any]]:
    """Evaluate the checkpoint's policy and ``train.eval_planners`` on each of ``train.eval_maps``.

    Writes ``<out_dir>/<map>/path_<planner>.png`` and the policy's ``episode_policy.gif``;
    returns one evaluate-schema document per map.
    """
    documents = []
    for name in cfg.train.eval_maps:
        gmap = load_map(str(name))
        planners = build_planners(cfg, ["policy", *cfg.train.eval_planners], checkpoint=checkpoint)
        doc = evaluate_map(gmap, planners, env_cfg=cfg.env,
                           episodes=int(cfg.train.eval_episodes),
                           max_steps=eval_max_steps(cfg, gmap, env_override=False), seed=int(cfg.seed),
                           label=str(name), device=str(cfg.device))
        folder = out_dir / Path(str(name)).stem
        if bool(cfg.eval.pictures):
            write_pictures(gmap, doc, folder)
            policy = next(p for p in doc["planners"] if p["planner"] == "policy")
            render_episode_gif(gmap, [tuple(s) for s in policy["path"]], folder / "episode_policy.gif")
        if tracker is not None:
            tracker.log_summary({f"eval/{Path(str(name)).stem}/{p['planner']}/{k}": float(p[k])
                                 for p in doc["planners"] for k in LOGGED})
        documents.append(doc)
    return documents
