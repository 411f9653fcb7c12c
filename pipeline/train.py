"""``task=train``: train a policy, track it in MLflow, checkpoint it, evaluate it zero-shot."""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from components.training.checkpoint import load_checkpoint, restore_rng, rng_state, save_checkpoint
from components.training.loop import LoopConfig, LoopState, train_loop
from components.tracking.mlflow_run import TrackedRun, default_uri
from pipeline.builders import elite_marker, make_env, make_trainer, plain, training_maps
from pipeline.errors import ConfigError
from pipeline.evaluate_policy import evaluate_trained
from pipeline.outputs import output_dir

log = logging.getLogger(__name__)


def run_name(cfg: DictConfig) -> str:
    """``<algo>-<variant>-<map>-s<seed>[<tracking.run_suffix>]``: MLflow run name, checkpoint folder."""
    map_name = Path(str(cfg.env.map)).stem
    suffix = cfg.tracking.get("run_suffix") or ""
    return f"{cfg.algo.name}-{cfg.variant.name}-{map_name}-s{cfg.seed}{suffix}"


def run_tags(cfg: DictConfig) -> dict[str, Any]:
    return {"variant": cfg.variant.name, "algo": cfg.algo.name, "map": str(cfg.env.map), "seed": cfg.seed,
            "task": "train", "shaping_base": cfg.shaping.base}


def greedy_cap(cfg: DictConfig, maps: list) -> int:
    """Cap of the greedy checks during training: ``train.eval_max_steps``, or just past the target
    (a longer episode cannot count as solved), or four steps a tile; never past ``env.max_steps``."""
    t = cfg.train
    if t.eval_max_steps is not None:
        return int(t.eval_max_steps)
    auto = math.floor(t.target_steps) + 1 if t.target_steps is not None else 4 * max(m.reachable_tiles for m in maps)
    return min(int(cfg.env.max_steps), auto)


def loop_config(cfg: DictConfig, maps: list) -> LoopConfig:
    t = cfg.train
    try:
        return LoopConfig(frames=t.frames, max_seconds=t.max_seconds, eval_every=int(t.eval_every),
                          eval_max_steps=greedy_cap(cfg, maps), target_steps=t.target_steps,
                          checkpoint_every=int(t.checkpoint_every), progress=bool(t.progress))
    except ValueError as err:
        raise ConfigError(str(err)) from err


def _resume_state(cfg: DictConfig, path: Path) -> dict | None:
    if not bool(cfg.train.resume):
        return None
    if not path.is_file():
        raise ConfigError(f"train.resume: no checkpoint at {str(path)!r} for run {run_name(cfg)!r}; "
                          "run without train.resume=true to start one")
    return load_checkpoint(path)


def init_weights(cfg: DictConfig, trainer) -> None:
    """``train.init_from``: start from another run's weights (transfer learning)."""
    source = cfg.train.init_from
    if source is None:
        return
    state = load_checkpoint(source)
    if state.get("algo") != trainer.algo:
        raise ConfigError(f"train.init_from: expected a {trainer.algo!r} checkpoint, got {state.get('algo')!r}")
    try:
        trainer.load_state_dict(state["trainer"], weights_only=True)
    except RuntimeError as err:
        raise ConfigError(f"train.init_from: the checkpoint's network does not fit this variant ({err})") from err


def train(cfg: DictConfig) -> dict[str, Any]:
    """Train per ``cfg`` (importable: studies and notebooks call this); returns the train summary."""
    torch.manual_seed(int(cfg.seed))
    maps = training_maps(cfg)
    env = make_env(cfg, maps, seed=int(cfg.seed))
    eval_env = None
    if int(cfg.train.eval_every) > 0:  # its transforms build path tables: only when checks run
        eval_env = make_env(cfg, maps, n_envs=1 if cfg.env.start == "fixed" and len(maps) == 1 else 32,
                            seed=int(cfg.seed) + 1)
    trainer = make_trainer(cfg, env)
    ckpt_path = Path(str(cfg.train.checkpoint_dir)) / run_name(cfg) / "last.pt"
    resumed = _resume_state(cfg, ckpt_path)
    state = LoopState()
    if resumed is not None:
        trainer.load_state_dict(resumed["trainer"])
        state = LoopState(**resumed["loop"])
        restore_rng(resumed["rng"], env.base_env._rng)
        log.info("resuming %s at %d frames", run_name(cfg), state.frames)
    else:
        init_weights(cfg, trainer)
    tracker = TrackedRun(default_uri(cfg.tracking.uri), str(cfg.tracking.experiment), run_name(cfg),
                         run_tags(cfg), run_id=resumed["run_id"] if resumed else None)
    resolved = plain(cfg)
    tracker.log_params(resolved)

    def on_checkpoint(part: dict[str, Any]) -> None:
        save_checkpoint(ckpt_path, {**part, "rng": rng_state(env.base_env._rng), "run_id": tracker.run_id,
                                    "config": resolved, "variant": resolved["variant"]})

    start = time.perf_counter()
    try:
        state = train_loop(env, trainer, loop_config(cfg, maps), state=state, eval_env=eval_env,
                           elite=elite_marker(cfg, env), on_metrics=tracker.log_metrics,
                           on_checkpoint=on_checkpoint)
    except BaseException:
        tracker.finish("KILLED")
        raise
    summary = {"frames": state.frames, "iterations": state.iteration, "wall_s": round(state.wall_s, 2),
               "session_wall_s": round(time.perf_counter() - start, 2), "solved_at_s": state.solved_at_s,
               "solved_at_frames": state.solved_at_frames, "checkpoint": str(ckpt_path),
               "run_id": tracker.run_id, "metrics": state.last_metrics}
    return {"summary": summary, "tracker": tracker, "trainer": trainer, "env": env}


def train_task(cfg: DictConfig) -> dict[str, Any]:
    """The ``task=train`` entry: train, evaluate zero-shot, write ``results.json``, log artefacts."""
    out_dir = output_dir()
    result = train(cfg)
    tracker, summary = result["tracker"], result["summary"]
    try:
        evaluations = evaluate_trained(cfg, Path(summary["checkpoint"]), out_dir, tracker)
        document = {"train": summary, "evaluations": evaluations}
        results = out_dir / "results.json"
        results.write_text(json.dumps(document, indent=2))
        (out_dir / "config.yaml").write_text(OmegaConf.to_yaml(plain(cfg)))
        for path in [results, out_dir / "config.yaml", Path(summary["checkpoint"])]:
            tracker.log_artifact(path)
        for picture in sorted(out_dir.rglob("*.png")) + sorted(out_dir.rglob("*.gif")):
            tracker.log_artifact(picture, "pictures")
        trainer = result["trainer"]
        tracker.log_model(trainer.network, trainer.obs_dim)
        tracker.finish()
    except BaseException:
        tracker.finish("FAILED")
        raise
    return document
