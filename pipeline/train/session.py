"""One training session: the envs, the trainer, resume or warm start, the tracked run, the loop.

:func:`train` is what ``task=train``, the studies and the notebooks call. It receives checked
settings (:func:`~pipeline.settings.load.load_settings`), so a bad value has stopped before
the MLflow run exists; from the moment the run exists, whatever stops the training ends the
run in its true state (:mod:`pipeline.runs.ending`).
"""

from __future__ import annotations

import logging
import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
from omegaconf import DictConfig

from components.tracking.mlflow_run import TrackedRun
from components.tracking.schema import EPISODES, FIG9_STEPS, train_summary
from components.training.run_state.checkpoint import load_checkpoint, restore_rng, rng_state, save_checkpoint
from components.training.reports.learning_checks import learning_gaps, weights_digest
from components.training.loop import LoopConfig, LoopState, loop_checkpoint, train_loop
from components.training.run_state.resume import maps_fingerprint
from components.training.run_state.run_lock import RunLock
from pipeline.build import elite_marker, make_env, make_trainer
from pipeline.runs import interrupts
from pipeline.runs.ending import end_run
from pipeline.runs.tracking import open_train_run
from pipeline.settings.errors import ConfigError
from pipeline.settings.load import Settings, load_settings, prepare
from pipeline.settings.resume import checkpoint_path
from pipeline.train.metrics_queue import CheckpointedMetrics, stored_episodes
from pipeline.train.warm_start import warm_start
from pipeline.train.workers import start_collection

log = logging.getLogger(__name__)
#: Run tag of a training that ended without learning (its value says why).
LEARNED_NOTHING_TAG = "learned_nothing"
OnMetrics = Callable[[dict[str, float], int], None]


def train(config: Settings | DictConfig, parent_run_id: str | None = None,
          on_metrics: OnMetrics | None = None) -> dict[str, Any]:
    """One training of a composed config (checked and prepared here) or of settings: see :func:`run_session`.

    Studies, benchmarks and notebooks call this with the config of one run.
    """
    return run_session(prepare(load_settings(config, study=False)), parent_run_id, on_metrics)


def run_session(settings: Settings, parent_run_id: str | None = None,
                on_metrics: OnMetrics | None = None) -> dict[str, Any]:
    """Train per the prepared settings; returns the train summary and the parts (run, trainer, env, lock).

    Args:
        settings: the run's settings, checked and prepared (:func:`~pipeline.settings.load.prepare`).
        parent_run_id: nests the training run under another run (a study's).
        on_metrics: called with ``(metrics, frames)`` after every iteration too (studies report
            the greedy checks to their pruner from it; an exception it raises stops the run).

    A resumed run whose training had finished (killed during the final evaluation) trains no
    further.
    """
    torch.manual_seed(settings.seed)
    _say_budget(settings.train.frames, settings.algo.frames_per_batch, settings.env.n_envs)
    maps = settings.maps
    env = make_env(settings, maps, seed=settings.seed)
    eval_env = None
    if settings.train.eval_every > 0:  # its transforms build path tables: only when checks run
        single = settings.env.start == "fixed" and len(maps) == 1
        eval_env = make_env(settings, maps, n_envs=1 if single else 32, seed=settings.seed + 1)
    trainer = make_trainer(settings, env)
    state, cloned, resumed = LoopState(), None, settings.resume
    if resumed is not None:
        trainer.load_state_dict(resumed.state["trainer"])
        state = LoopState(**resumed.state["loop"])
        state.updates = resumed.state["loop"].get("updates", state.iteration)  # older checkpoints did not count them
        restore_rng(resumed.state["rng"], env.base_env._rng)
        log.info("resuming %s at %d frames", settings.run_key, state.frames)
    else:
        init_weights(settings, trainer)
        cloned = warm_start(settings, trainer, maps)
    tracker = open_train_run(settings, run_tags(settings), run_id=None if resumed is None else resumed.run_id,
                             parent_run_id=parent_run_id)
    session = _Session(env, eval_env, trainer, elite_marker(settings, env), loop_config(settings),
                       None if resumed is None else resumed.lock, maps_fingerprint(maps))
    try:  # from here on, whatever stops the run ends it in its true state
        return _tracked_training(settings, tracker, session, state, cloned, on_metrics)
    except BaseException as err:
        end_run(tracker, err)
        if session.lock is not None:
            session.lock.release()  # now, not whenever the traceback's frames are collected
        raise


def _say_budget(frames: int, frames_per_batch: int, rows: int) -> None:
    """A budget that is not a whole number of batches ends with the batch that reaches it (never cut short).

    A batch holds ``frames_per_batch`` rounded up to a whole number of steps of every row
    (TorchRL's collector does so, and warns).
    """
    batch = -(-frames_per_batch // rows) * rows
    if frames % batch:
        batches = -(-frames // batch)
        log.info("train.frames=%d is not a whole number of batches of %d frames: training ends after batch %d, "
                 "at %d frames (a batch is never cut short)", frames, batch, batches, batches * batch)


def run_tags(settings: Settings) -> dict[str, Any]:
    tags: dict[str, Any] = {"variant": settings.variant.name, "algo": settings.algo.name, "map": settings.env.map,
                            "seed": settings.seed, "task": "train", "kind": "train"}
    if "shaping.base" in settings.train_params:  # only where the variant shapes its reward
        tags["shaping_base"] = settings.shaping_base
    return tags


def greedy_cap(settings: Settings) -> int:
    """Cap of the greedy checks during training: ``train.eval_max_steps``, or just past the target
    (a longer episode cannot count as solved), or four steps a tile; never past ``env.max_steps``."""
    t = settings.train
    if t.eval_max_steps is not None:
        return t.eval_max_steps
    auto = math.floor(t.target_steps) + 1 if t.target_steps is not None else \
        4 * max(m.reachable_tiles for m in settings.maps)
    return min(settings.env.max_steps, auto)


def loop_config(settings: Settings) -> LoopConfig:
    t = settings.train
    return LoopConfig(frames=t.frames, max_seconds=t.max_seconds, eval_every=t.eval_every,
                      eval_max_steps=greedy_cap(settings), target_steps=t.target_steps,
                      stop_when_solved=t.stop_when_solved,
                      checkpoint_every=t.checkpoint_every, progress=t.progress, episodes=t.episodes,
                      collect_threads=t.collect_threads, update_threads=t.update_threads)


def init_weights(settings: Settings, trainer) -> None:
    """``train.init_from``: start from another run's weights (transfer learning)."""
    source = settings.train.init_from
    if source is None:
        return
    try:
        state = load_checkpoint(source)
    except (FileNotFoundError, ValueError) as err:
        raise ConfigError(f"train.init_from: {err}") from err
    if state.get("algo") != trainer.algo:
        raise ConfigError(f"train.init_from: expected a {trainer.algo!r} checkpoint, got {state.get('algo')!r}")
    weights = state.get("trainer")
    if not isinstance(weights, dict):
        raise ConfigError(f"train.init_from: expected a training checkpoint holding the trainer's weights, got "
                          f"trainer={type(weights).__name__} in {source!r}")
    try:
        trainer.load_state_dict(weights, weights_only=True)
    except (RuntimeError, KeyError, TypeError, AttributeError) as err:
        raise ConfigError(f"train.init_from: the checkpoint's network does not fit this variant ({err})") from err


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


def _metrics_logger(queue: CheckpointedMetrics) -> OnMetrics:
    """Per-iteration metrics at step = frames, and Fig. 9's steps per episode at step = episodes."""
    def on_metrics(metrics: dict[str, float], frames: int) -> None:
        interrupts.check()  # a Ctrl-C that a finalizer swallowed stops the run here
        queue.add(metrics, frames)
        if "train/episode_steps" in metrics:
            queue.add({FIG9_STEPS: metrics["train/episode_steps"]}, int(metrics[EPISODES]), at=frames)
    return on_metrics


def _metric_queue(tracker: TrackedRun, resumed: dict | None, state: LoopState) -> CheckpointedMetrics:
    """The run's metric queue (:mod:`pipeline.train.metrics_queue`); on resume, the checkpoint's unsent
    points are sent first, and a store ahead of the checkpoint (``last.pt`` damaged) is not written again."""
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


def _tracked_training(settings: Settings, tracker: TrackedRun, session: _Session, state: LoopState,
                      cloned: dict | None, on_metrics: OnMetrics | None) -> dict[str, Any]:
    """Train inside the run ``tracker`` holds (see :func:`train`)."""
    env, trainer, resumed = session.env, session.trainer, settings.resume
    ckpt_path = checkpoint_path(settings.train.checkpoint_dir, settings.run_key, tracker.run_id)
    session.lock = session.lock or RunLock(ckpt_path.parent)  # a new run's folder: no one else knows it yet
    tracker.set_tags({"checkpoint": str(ckpt_path)})
    if resumed is not None and resumed.changes:
        log.warning("resumed with changes (train.resume_override=true): %s", "; ".join(resumed.changes))
        tracker.set_tags({"resumed_with_changes": "; ".join(resumed.changes)[:5000]})
    tracker.log_params(dict(settings.train_params))
    resolved = dict(settings.resolved)
    # The weights a fresh run starts from (after any warm start): "unchanged" is judged against them.
    initial = resumed.state.get("initial_weights") if resumed is not None else weights_digest(trainer.network)
    queue = _metric_queue(tracker, None if resumed is None else dict(resumed.state), state)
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
    collection = start_collection(settings, trainer, state.frames)  # None: the loop collects itself
    try:
        state = train_loop(env, trainer, session.loop_cfg, state=state, eval_env=session.eval_env,
                           elite=session.elite, on_metrics=_both(_metrics_logger(queue), on_metrics),
                           on_checkpoint=on_checkpoint, checkpoint_due=queue.due, collector=collection)
    finally:
        if collection is not None:
            collection.shutdown()
    tracker.flush()
    gaps = learning_gaps(episodes=state.episodes, updates=state.updates, elite=session.elite is not None,
                         initial_digest=initial, final_digest=weights_digest(trainer.network))
    if gaps:
        _warn_learned_nothing(settings, tracker, gaps)
    tracker.log_summary(train_summary(state.frames, state.wall_s, state.solved_at_frames, state.solved_at_s),
                        step=state.frames)
    summary = {"frames": state.frames, "iterations": state.iteration, "wall_s": round(state.wall_s, 2),
               "session_wall_s": round(time.perf_counter() - start, 2), "solved_at_s": state.solved_at_s,
               "solved_at_frames": state.solved_at_frames, "episodes": state.episodes, "checkpoint": str(ckpt_path),
               "run_id": tracker.run_id, "run_name": tracker.run_name, "metrics": state.last_metrics,
               "learned_nothing": gaps}
    return {"summary": summary, "tracker": tracker, "trainer": trainer, "env": env, "lock": session.lock,
            "settings": settings}


def _warn_learned_nothing(settings: Settings, tracker: TrackedRun, gaps: list[str]) -> None:
    """One warning line and the tag ``learned_nothing`` for a run that ends without learning."""
    model = "registered anyway (tracking.register_untrained=true)" if settings.tracking.register_untrained else \
        "not registered as a model (tracking.register_untrained=true registers it)"
    print(f"warning: run {tracker.run_name} learned nothing: {'; '.join(gaps)}; {model}; give it more "
          "train.frames or train.max_seconds", file=sys.stderr)
    tracker.set_tags({LEARNED_NOTHING_TAG: "; ".join(gaps)})


def _both(first: OnMetrics, second: OnMetrics | None) -> OnMetrics:
    if second is None:
        return first

    def call(metrics: dict[str, float], frames: int) -> None:
        first(metrics, frames)
        second(metrics, frames)
    return call
