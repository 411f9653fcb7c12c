"""``task=train``: train a policy, track it in MLflow, checkpoint it, evaluate it zero-shot."""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from mlflow.exceptions import MlflowException
from omegaconf import DictConfig, OmegaConf

from components.evaluation.table_i import write_table_i
from components.tracking.curves import learning_curves_png
from components.tracking.mlflow_run import TrackedRun, store_error
from components.tracking.schema import EPISODES, FIG9_STEPS, train_summary
from components.training.learning_checks import learning_gaps, weights_digest
from components.training.checkpoint import load_checkpoint, load_latest, restore_rng, rng_state, save_checkpoint
from components.training.run_lock import RunLock, RunLocked
from components.training.loop import LoopConfig, LoopState, loop_checkpoint, train_loop
from pipeline import interrupts
from pipeline.builders import check_shaping, elite_marker, make_env, make_trainer, plain, training_maps
from pipeline.envs import start_mode
from pipeline.errors import ConfigError
from pipeline.evaluate_policy import ZeroShot, evaluate_trained
from pipeline.outputs import output_dir
from pipeline.params import train_params
from pipeline.run_checks import check_run_config
from pipeline.resume_checks import check_resume, maps_fingerprint
from pipeline.run_end import end_run
from pipeline.store_checks import check_store
from pipeline.train_checks import check_train_config
from pipeline.train_metrics import CheckpointedMetrics, stored_episodes
from pipeline.policy_model import log_policy
from pipeline.tracking import checkpoint_path, open_train_run, resume_run
from pipeline.warm_start import warm_start

log = logging.getLogger(__name__)
#: Run tag of a training that ended without learning (its value says why).
LEARNED_NOTHING_TAG = "learned_nothing"


def run_name(cfg: DictConfig) -> str:
    """``<algo>-<variant>-<map>-s<seed>[<tracking.run_suffix>]``: the run key (run name, checkpoint folder).

    Later runs of the same key are named ``<key>-r2``, ``<key>-r3``, ... (see ``pipeline.tracking``).
    """
    map_name = Path(str(cfg.env.map)).stem
    suffix = cfg.tracking.get("run_suffix") or ""
    return f"{cfg.algo.name}-{cfg.variant.name}-{map_name}-s{cfg.seed}{suffix}"


def run_tags(cfg: DictConfig) -> dict[str, Any]:
    return {"variant": cfg.variant.name, "algo": cfg.algo.name, "map": str(cfg.env.map), "seed": cfg.seed,
            "task": "train", "kind": "train", "shaping_base": cfg.shaping.base}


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
                          checkpoint_every=int(t.checkpoint_every), progress=bool(t.progress),
                          episodes=t.get("episodes"))
    except ValueError as err:
        raise ConfigError(str(err)) from err


def _resume_state(cfg: DictConfig, maps: list) -> tuple[str | None, dict | None, RunLock | None]:
    """``train.resume``: the newest run of this run key, its checkpoint and its lock (else Nones).

    The lock is taken before the checkpoint is read: a second resume of the same run stops
    here in one line. The checkpoint's settings and maps are compared with this command's
    (:mod:`pipeline.resume_checks`); the changes allowed by ``train.resume_override`` are
    under the state's ``resume_changes``.
    """
    if not bool(cfg.train.resume):
        return None, None, None
    run_id, path = resume_run(cfg, run_name(cfg))
    try:
        lock = RunLock(path.parent)
    except RunLocked as err:
        raise ConfigError(f"train.resume: run {run_name(cfg)!r} ({run_id}) is not free: {err}; wait for that "
                          "process to end") from err
    try:
        state, _ = load_latest(path)  # last.pt, or the previous one when last.pt is damaged
    except (FileNotFoundError, ValueError) as err:
        raise ConfigError(f"train.resume: {err}; run without train.resume=true to start a new run") from err
    if not isinstance(state.get("loop"), dict) or "trainer" not in state:
        raise ConfigError(f"train.resume: {str(path)!r} is not a training checkpoint (no trainer or counters)")
    state["resume_changes"] = check_resume(state, plain(cfg), maps, bool(cfg.train.get("resume_override", False)))
    return run_id, state, lock


def init_weights(cfg: DictConfig, trainer) -> None:
    """``train.init_from``: start from another run's weights (transfer learning)."""
    source = cfg.train.init_from
    if source is None:
        return
    try:
        state = load_checkpoint(str(source))
    except (FileNotFoundError, ValueError) as err:
        raise ConfigError(f"train.init_from: {err}") from err
    if state.get("algo") != trainer.algo:
        raise ConfigError(f"train.init_from: expected a {trainer.algo!r} checkpoint, got {state.get('algo')!r}")
    try:
        trainer.load_state_dict(state["trainer"], weights_only=True)
    except (RuntimeError, KeyError) as err:
        raise ConfigError(f"train.init_from: the checkpoint's network does not fit this variant ({err})") from err


def store_call(cfg: DictConfig, call, *args, **kwargs):
    """``call(*args, **kwargs)`` with an MLflow store that cannot be opened reported in one line."""
    try:
        return call(*args, **kwargs)
    except MlflowException as err:
        raise ConfigError(str(store_error(str(cfg.tracking.get("uri")), err))) from err


def _metrics_logger(queue: CheckpointedMetrics):
    """Per-iteration metrics at step = frames, and Fig. 9's steps per episode at step = episodes."""
    def on_metrics(metrics: dict[str, float], frames: int) -> None:
        interrupts.check()  # a Ctrl-C that a finalizer swallowed stops the run here
        queue.add(metrics, frames)
        if "train/episode_steps" in metrics:
            queue.add({FIG9_STEPS: metrics["train/episode_steps"]}, int(metrics[EPISODES]), at=frames)
    return on_metrics


def _metric_queue(tracker: TrackedRun, resumed: dict | None, state: LoopState) -> CheckpointedMetrics:
    """The run's metric queue (:mod:`pipeline.train_metrics`); on resume, the checkpoint's unsent points
    are sent first, and a store ahead of the checkpoint (``last.pt`` damaged) is not written again."""
    if resumed is None:
        return CheckpointedMetrics(tracker)
    queue = CheckpointedMetrics(tracker, skip_until=max(state.frames, tracker.resumed_after))
    sent = queue.replay(resumed.get("outbox", []))
    if tracker.resumed_after > state.frames:  # the count goes on from what the store shows, never down
        state.episodes = max(state.episodes, stored_episodes(tracker))
        log.warning("the store holds steps up to %d frames, past this checkpoint's %d: those are not logged "
                    "again", tracker.resumed_after, state.frames)
    log.info("resume: %d metric points the checkpoint held were sent", sent)
    return queue


def train(cfg: DictConfig, parent_run_id: str | None = None,
          on_metrics: Callable[[dict[str, float], int], None] | None = None) -> dict[str, Any]:
    """Train per ``cfg`` (importable: studies and notebooks call this); returns the train summary.

    ``parent_run_id`` nests the training run under another run (a study's).
    ``on_metrics(metrics, frames)`` is called after every iteration too (studies report the
    greedy checks to their pruner from it; an exception it raises stops the run). Everything
    the user gave is checked before the MLflow run is made, so a bad value leaves no empty
    run behind. A resumed run whose training had finished (killed during the final
    evaluation) trains no further.
    """
    check_run_config(cfg)
    check_train_config(cfg)
    check_shaping(cfg)
    torch.manual_seed(int(cfg.seed))
    maps = training_maps(cfg)
    loop_cfg = loop_config(cfg, maps)
    check_store(cfg)  # last of the checks: a new SQLite store's tables take seconds to make
    run_id, resumed, lock = store_call(cfg, _resume_state, cfg, maps)
    env = make_env(cfg, maps, seed=int(cfg.seed))
    eval_env = None
    if int(cfg.train.eval_every) > 0:  # its transforms build path tables: only when checks run
        eval_env = make_env(cfg, maps, n_envs=1 if start_mode(cfg.env) == "fixed" and len(maps) == 1 else 32,
                            seed=int(cfg.seed) + 1)
    trainer = make_trainer(cfg, env)
    state, cloned = LoopState(), None
    if resumed is not None:
        trainer.load_state_dict(resumed["trainer"])
        state = LoopState(**resumed["loop"])
        state.updates = resumed["loop"].get("updates", state.iteration)  # older checkpoints did not count them
        restore_rng(resumed["rng"], env.base_env._rng)
        log.info("resuming %s at %d frames", run_name(cfg), state.frames)
    else:
        init_weights(cfg, trainer)
        cloned = warm_start(cfg, trainer, maps)
    elite = elite_marker(cfg, env)
    tracker = store_call(cfg, open_train_run, cfg, run_name(cfg), run_tags(cfg), run_id=run_id,
                         parent_run_id=parent_run_id)
    session = _Session(env, eval_env, trainer, elite, loop_cfg, lock, maps_fingerprint(maps))
    try:  # from here on, whatever stops the run ends it in its true state (pipeline/run_end.py)
        return _tracked_training(cfg, tracker, session, state, resumed, cloned, on_metrics)
    except BaseException as err:
        end_run(tracker, err)
        if session.lock is not None:
            session.lock.release()  # now, not whenever the traceback's frames are collected
        raise


@dataclass
class _Session:
    """What one training session works with: its envs, trainer, ES hold and loop settings."""

    env: Any
    eval_env: Any
    trainer: Any
    elite: Any
    loop_cfg: LoopConfig
    lock: RunLock | None  # a resume's, taken before its checkpoint was read; a new run's is taken here
    maps_fingerprint: str


def _tracked_training(cfg: DictConfig, tracker: TrackedRun, session: _Session, state: LoopState,
                      resumed: dict | None, cloned: dict | None,
                      on_metrics: Callable[[dict[str, float], int], None] | None) -> dict[str, Any]:
    """Train inside the run ``tracker`` holds (see :func:`train`)."""
    env, trainer = session.env, session.trainer
    ckpt_path = checkpoint_path(cfg, run_name(cfg), tracker.run_id)
    session.lock = session.lock or RunLock(ckpt_path.parent)  # a new run's folder: no one else knows it yet
    tracker.set_tags({"checkpoint": str(ckpt_path)})
    if resumed is not None and resumed["resume_changes"]:
        log.warning("resumed with changes (train.resume_override=true): %s", "; ".join(resumed["resume_changes"]))
        tracker.set_tags({"resumed_with_changes": "; ".join(resumed["resume_changes"])[:5000]})
    tracker.log_params(train_params(cfg))
    resolved = plain(cfg)
    # The weights a fresh run starts from (after any warm start): "unchanged" is judged against them.
    initial = resumed.get("initial_weights") if resumed is not None else weights_digest(trainer.network)
    queue = _metric_queue(tracker, resumed, state)
    if cloned:
        queue.add({f"warm_start/{k}": v for k, v in cloned.items()}, 0)

    def on_checkpoint(part: dict[str, Any]) -> None:
        # Every flush is a checkpoint: the points go to the store after the checkpoint holding them.
        save_checkpoint(ckpt_path, {**part, "rng": rng_state(env.base_env._rng), "run_id": tracker.run_id,
                                    "config": resolved, "variant": resolved["variant"], "initial_weights": initial,
                                    "maps_fingerprint": session.maps_fingerprint, "outbox": queue.outbox()})
        queue.send()

    if resumed is None:  # from now on a kill at any moment can resume into this run
        on_checkpoint(loop_checkpoint(trainer, state))
    start = time.perf_counter()
    state = train_loop(env, trainer, session.loop_cfg, state=state, eval_env=session.eval_env,
                       elite=session.elite, on_metrics=_both(_metrics_logger(queue), on_metrics),
                       on_checkpoint=on_checkpoint, checkpoint_due=queue.due)
    tracker.flush()
    gaps = learning_gaps(episodes=state.episodes, updates=state.updates, elite=session.elite is not None,
                         initial_digest=initial, final_digest=weights_digest(trainer.network))
    if gaps:
        _warn_learned_nothing(cfg, tracker, gaps)
    tracker.log_summary(train_summary(state.frames, state.wall_s, state.solved_at_frames, state.solved_at_s),
                        step=state.frames)
    summary = {"frames": state.frames, "iterations": state.iteration, "wall_s": round(state.wall_s, 2),
               "session_wall_s": round(time.perf_counter() - start, 2), "solved_at_s": state.solved_at_s,
               "solved_at_frames": state.solved_at_frames, "episodes": state.episodes, "checkpoint": str(ckpt_path),
               "run_id": tracker.run_id, "run_name": tracker.run_name, "metrics": state.last_metrics,
               "learned_nothing": gaps}
    return {"summary": summary, "tracker": tracker, "trainer": trainer, "env": env, "lock": session.lock}


def _warn_learned_nothing(cfg: DictConfig, tracker: TrackedRun, gaps: list[str]) -> None:
    """One warning line and the tag ``learned_nothing`` for a run that ends without learning."""
    asked = bool(cfg.tracking.get("register_untrained", False))
    model = "registered anyway (tracking.register_untrained=true)" if asked else \
        "not registered as a model (tracking.register_untrained=true registers it)"
    print(f"warning: run {tracker.run_name} learned nothing: {'; '.join(gaps)}; {model}; give it more "
          "train.frames or train.max_seconds", file=sys.stderr)
    tracker.set_tags({LEARNED_NOTHING_TAG: "; ".join(gaps)})


def _artefacts(cfg: DictConfig, out_dir: Path, zeroshot: ZeroShot,
               tracker: TrackedRun) -> list[tuple[Path, str | None]]:
    """Files for the run: results, config, Table I, learning curves, each map's policy pictures."""
    files: list[tuple[Path, str | None]] = [(out_dir / "results.json", None), (out_dir / "config.yaml", None)]
    if zeroshot.documents:
        label = f"{cfg.algo.name}-{cfg.variant.name}"
        files += [(f, "table_i") for f in write_table_i(zeroshot.documents[0], out_dir / "table_i", label)]
    curves = learning_curves_png(tracker.client, tracker.run_id, out_dir / "learning_curves.png", tracker.run_name)
    if curves is not None:
        files.append((curves, None))
    for doc in zeroshot.documents:
        stem = Path(str(doc["map"])).stem
        files += [(out_dir / stem / name, f"pictures/{stem}") for name in ("path_policy.png", "episode_policy.gif")]
    return files


def _describe(tracker: TrackedRun, summary: dict[str, Any], zeroshot: ZeroShot) -> None:
    lines = [f"Checkpoint: `{summary['checkpoint']}`."]
    if zeroshot.skipped:
        lines.append(zeroshot.skipped)
    if zeroshot.links:
        lines.append("Baselines: " + ", ".join(f"[{name}]({url})" for name, url in zeroshot.links.items()) + ".")
    tracker.set_tags({"mlflow.note.content": "\n\n".join(lines)})


def _both(first: Callable[[dict[str, float], int], None], second: Callable[[dict[str, float], int], None] | None
          ) -> Callable[[dict[str, float], int], None]:
    if second is None:
        return first

    def call(metrics: dict[str, float], frames: int) -> None:
        first(metrics, frames)
        second(metrics, frames)
    return call


def _has_model(tracker: TrackedRun) -> bool:
    """Whether the run logged its model already (a resumed finished run): its tag, or a registered version."""
    if "model_name" in tracker.client.get_run(tracker.run_id).data.tags:
        return True
    return bool(tracker.client.search_model_versions(f"run_id='{tracker.run_id}'", max_results=1))


def train_task(cfg: DictConfig) -> dict[str, Any]:
    """The ``task=train`` entry: train, evaluate zero-shot, write ``results.json``, log artefacts."""
    out_dir = output_dir()
    result = train(cfg)
    tracker, summary, trainer = result["tracker"], result["summary"], result["trainer"]
    try:
        zeroshot = evaluate_trained(cfg, Path(summary["checkpoint"]), out_dir, tracker, obs_dim=trainer.obs_dim,
                                    frames=summary["frames"])
        document = {"train": summary, "evaluations": zeroshot.documents}
        if zeroshot.skipped:
            document["skipped"] = zeroshot.skipped
        (out_dir / "results.json").write_text(json.dumps(document, indent=2))
        (out_dir / "config.yaml").write_text(OmegaConf.to_yaml(plain(cfg)))
        for path, folder in _artefacts(cfg, out_dir, zeroshot, tracker):
            tracker.log_artifact(path, folder)
        tracker.log_artifact(summary["checkpoint"], "checkpoint")
        _describe(tracker, summary, zeroshot)
        if _has_model(tracker):
            log.info("run %s already holds its model: nothing registered again", tracker.run_name)
        elif not summary["learned_nothing"] or bool(cfg.tracking.get("register_untrained", False)):
            log_policy(cfg, trainer, result["env"], tracker)
        interrupts.check()
        tracker.finish()
    except BaseException as err:
        end_run(tracker, err)
        raise
    finally:
        result["lock"].release()
    print(f"run {tracker.run_name} ({tracker.run_id}); checkpoint {summary['checkpoint']}")
    return document
