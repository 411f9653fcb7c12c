"""The training loop every algorithm shares: collect, mark the elite set, update, report."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from tqdm.auto import tqdm

from components.training.collectors.parallel import CollectorFailed
from components.training.collectors.per_worker import PerWorker, hold_like
from components.training.elite_hold import EliteHold
from components.training.reports.episode_stats import EpisodeTracker, finite
from components.tracking.schema import greedy_metrics
from components.training.greedy.fast import GreedyCheck
from components.training.reports.solved import check_solved


class TrainingDiverged(FloatingPointError):
    """A loss became NaN or infinite: the weights are lost, the run cannot go on."""


class Trainer(Protocol):
    """What the loop needs of an algorithm (``PPOTrainer``, ``DQNTrainer``).

    A trainer may also have ``learn_keys``: the batch keys its ``update`` reads; the loop
    then hands on only those (the ES hold copies every key it holds).
    """

    algo: str
    frames_per_batch: int
    collect_policy: nn.Module
    policy: nn.Module

    def step_schedules(self, frames: int) -> None: ...
    def update(self, batch: TensorDictBase, keep: torch.Tensor | None = None) -> dict[str, float]: ...
    def state_dict(self) -> dict: ...
    def load_state_dict(self, state: dict, weights_only: bool = False) -> None: ...
    def policy_spec(self) -> dict: ...


@dataclass
class LoopConfig:
    """When to stop, evaluate and checkpoint.

    Args:
        frames: the frame budget (all envs together).
        max_seconds: stop after this much wall time (``None``: no limit).
        eval_every: greedy evaluation every this many iterations (0: never).
        eval_max_steps: cap of a greedy evaluation episode.
        target_steps: a greedy check counts as solved only within this many steps on
            average (``None``: cleaning every training room is solved; :mod:`components.training.reports.solved`).
        stop_when_solved: stop at the first solve (``None``: when ``target_steps`` is set,
            the paper's literal reading; otherwise train the whole budget and record the solve).
        checkpoint_every: write a checkpoint every this many iterations (and at the end).
        progress: show a progress bar.
        episodes: stop once this many training episodes have ended (``None``: no episode
            budget). The paper counts its budgets in episodes (10,000 and 50,000).
        collect_threads: torch's intra-op threads while collecting and during greedy checks
            (the policy's forward and the transforms' ops on a few hundred rows: a second
            thread costs more in hand-offs than it saves, and on a busy machine it waits for
            a core). ``None`` keeps the count the loop started with. The count changes no
            result (measured bit for bit with 1 and 2 threads: ``benchmarks/data_digests.py``).
        update_threads: torch's intra-op threads during the learning update (minibatches of
            thousands of rows); ``None`` keeps the count the loop started with.
    """

    frames: int
    max_seconds: float | None = None
    eval_every: int = 2
    eval_max_steps: int = 100
    target_steps: float | None = None
    stop_when_solved: bool | None = None
    checkpoint_every: int = 10
    progress: bool = True
    episodes: int | None = None
    collect_threads: int | None = 1
    update_threads: int | None = None

    def __post_init__(self) -> None:
        if isinstance(self.frames, bool) or not isinstance(self.frames, int) or self.frames < 1:
            raise ValueError(f"train.frames: expected a positive integer, got {self.frames!r}")
        if self.episodes is not None and (isinstance(self.episodes, bool) or not isinstance(self.episodes, int)
                                          or self.episodes < 1):
            raise ValueError(f"train.episodes: expected a positive integer or null, got {self.episodes!r}")
        for name in ("collect_threads", "update_threads"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ValueError(f"train.{name}: expected a positive integer or null, got {value!r}")

    @property
    def stops_when_solved(self) -> bool:
        """Whether the first solve ends the training (``stop_when_solved``, by default: a target is set)."""
        return self.target_steps is not None if self.stop_when_solved is None else bool(self.stop_when_solved)


@dataclass
class LoopState:
    """Counters that a checkpoint carries, so a resumed run continues the step count."""

    iteration: int = 0
    frames: int = 0
    wall_s: float = 0.0
    solved_at_s: float | None = None
    solved_at_frames: int | None = None
    episodes: int = 0
    last_metrics: dict[str, float] = field(default_factory=dict)
    #: Iterations whose update received at least one transition (ES may hold them all back).
    updates: int = 0


#: Per-batch episode stats logged as learning curves; cleaned share and coverage of the training
#: episodes stay in the progress bar (constant 1.0 whenever every episode ends by cleaning).
#: ES variants add ``train/elite_dropped`` and ``train/elite_kept_share``.
CURVES = ("episode_steps", "return", "shaped_return")


def _iteration_metrics(stats: dict[str, float], losses: dict[str, float], episodes: int,
                       fps: float) -> dict[str, float]:
    out = {f"train/{k}": stats[k] for k in CURVES if k in stats}
    out["train/episodes"] = float(episodes)  # running count: the paper's Fig. 9 x-axis
    out.update({f"losses/{k}": v for k, v in losses.items()})
    out["perf/frames_per_s"] = fps
    return finite(out)


class _Threads:
    """torch's intra-op thread count per phase of the loop (``LoopConfig.collect_threads`` and
    ``update_threads``), set anew at the start of every phase, and restored at the end.

    Set every time, not once: a numba kernel's first parallel region (the env's path tables at
    its first reset) sets OpenMP's thread count, which torch reads, to numba's own count.
    """

    def __init__(self, config: LoopConfig) -> None:
        self.initial = torch.get_num_threads()
        self._collect = config.collect_threads or self.initial
        self._update = config.update_threads or self.initial

    def collecting(self) -> None:
        torch.set_num_threads(self._collect)

    def updating(self) -> None:
        torch.set_num_threads(self._update)

    def restore(self) -> None:
        torch.set_num_threads(self.initial)


def make_collector(env: EnvBase, trainer: Trainer) -> Collector:
    """The single-process collector: ``trainer.collect_policy`` on ``env``, batches of
    ``trainer.frames_per_batch`` frames, time last (``[N, T]``)."""
    # The batch is used up before the next one is collected: no copy of it (return_same_td),
    # and no trajectory ids (nothing reads them). The env's device given as the collector's:
    # left unset, the collector strips the device from its carried tensordict and casts it
    # back to the env's at every step (a TensorDict.to of every key, about 3% of a batch).
    return Collector(env, trainer.collect_policy, frames_per_batch=trainer.frames_per_batch, total_frames=-1,
                     device=env.device, auto_register_policy_transforms=False, return_same_td=True,
                     track_traj_ids=False)


def train_loop(env: EnvBase, trainer: Trainer, config: LoopConfig, *, state: LoopState | None = None,
               eval_env: EnvBase | None = None, elite: EliteHold | None = None,
               on_metrics: Callable[[dict[str, float], int], None] | None = None,
               on_checkpoint: Callable[[dict[str, Any]], None] | None = None,
               checkpoint_due: Callable[[], bool] | None = None,
               collector: Iterable[TensorDictBase] | None = None) -> LoopState:
    """Train ``trainer`` on ``env`` until the budget, the time limit or the target is reached.

    Args:
        env: the (transformed) training env; writes ``"observation"``.
        trainer: the algorithm.
        config: budget, evaluation and checkpoint cadence.
        state: counters to continue from (resume); a new run starts from zero.
        eval_env: env for greedy evaluation (default: no evaluation); played by
            ``GreedyCheck``, a plain-tensor loop with ``greedy_episodes``'s result (its
            rollout where the fast path does not apply).
        elite: ES: holds each episode's transitions until it ends and releases only finished
            episodes (``EliteHold``); ``None`` learns from every transition as collected.
        on_metrics: called with ``(metrics, frames)`` after every iteration.
        on_checkpoint: called with the loop's part of a checkpoint (trainer, counters).
        checkpoint_due: asked after every iteration; True writes a checkpoint then too (the
            tracked run checkpoints whenever its metrics are due to be sent).
        collector: what yields the ``[N, T]`` batches of ``env`` (a TorchRL collector, or a
            ``ParallelCollection`` of several workers, whose ``metrics`` join each
            iteration's; the caller keeps it and shuts it down); ``None``: the loop makes
            :func:`make_collector`'s and shuts it down at the end.

    A collector whose worker died (``CollectorFailed``) stops the loop after a checkpoint
    of the last finished iteration (``on_checkpoint``), from which a resume goes on.

    A ``state`` that already meets a stop condition (a resumed run whose training had
    finished) is returned as it is: no batch is collected, nothing is logged.
    """
    state = state or LoopState()
    if _should_stop(config, state):
        return state
    threads = _Threads(config)
    own = collector is None
    collector = make_collector(env, trainer) if own else collector
    threads.collecting()
    reachable = env.base_env.bank.reachable
    trackers = PerWorker(lambda rows: EpisodeTracker(rows, reachable), EpisodeTracker(env.batch_size[0], reachable))
    elites = None if elite is None else PerWorker(lambda rows: hold_like(elite, rows), elite)
    check = GreedyCheck(eval_env, trainer.policy) if eval_env is not None else None
    bar = tqdm(total=config.frames, initial=state.frames, unit="frames", disable=not config.progress,
               dynamic_ncols=True, desc=trainer.algo)
    start = time.perf_counter() - state.wall_s
    try:
        for batch in collector:
            threads.updating()
            metrics, stats = _learn(batch, trainer, trackers(batch), elites and elites(batch), state, start)
            metrics.update(getattr(collector, "metrics", {}))
            threads.collecting()  # the greedy check plays a few rows a step, as collection does
            if _solved(check, config, state, metrics):
                state.solved_at_s, state.solved_at_frames = state.wall_s, state.frames
            threads.collecting()  # again: the check's first reset may have started numba's threads
            state.last_metrics = metrics
            if on_metrics is not None:
                on_metrics(metrics, state.frames)
            bar.total = bar_total(config, state)
            bar.update(batch.numel())
            bar.set_postfix({**progress_postfix(stats), **episodes_postfix(config, state)}, refresh=False)
            stop = _should_stop(config, state)
            if stop:  # whichever budget ended it, the bar ends full
                bar.total = state.frames
            due = stop or state.iteration % config.checkpoint_every == 0 or (checkpoint_due is not None
                                                                            and checkpoint_due())
            if on_checkpoint is not None and due:
                on_checkpoint(loop_checkpoint(trainer, state))
            if stop:
                break
    except CollectorFailed:
        if on_checkpoint is not None:  # the counters and weights of the last whole iteration
            on_checkpoint(loop_checkpoint(trainer, state))
        raise
    finally:
        if own:
            collector.shutdown()
        bar.close()
        threads.restore()
    return state


def _learn(batch: TensorDictBase, trainer: Trainer, tracker: EpisodeTracker,
           elite: EliteHold | None, state: LoopState,
           start: float) -> tuple[dict[str, float], dict[str, float]]:
    """One iteration's learning: mark the elite set, update, advance the counters."""
    # Only what the update reads travels on (the ES hold copies every key it holds).
    keys = getattr(trainer, "learn_keys", None)
    learn, elite_stats = (batch if keys is None else batch.select(*keys, strict=False)), {}
    if elite is not None:  # ES: learn only from whole episodes that finished (EliteHold)
        learn = elite(learn)
        elite_stats = {"train/elite_dropped": float(elite.batch_dropped),
                       "train/elite_kept_share": elite.batch_released / max(elite.batch_released
                                                                            + elite.batch_discarded, 1)}
    stats = tracker.update(batch)
    state.episodes += int(stats.get("episodes", 0))
    losses = trainer.update(learn) if learn.batch_size.numel() else {}
    state.updates += int(learn.batch_size.numel() > 0)
    bad = {k: v for k, v in losses.items() if not math.isfinite(v)}
    if bad:
        raise TrainingDiverged(f"non-finite loss {bad} after {state.frames + batch.numel()} frames: the run diverged")
    state.iteration += 1
    state.frames += batch.numel()
    trainer.step_schedules(state.frames)
    state.wall_s = time.perf_counter() - start
    fps = state.frames / max(state.wall_s, 1e-9)
    return {**_iteration_metrics(stats, losses, state.episodes, fps), **elite_stats}, stats


def progress_postfix(stats: dict[str, float]) -> dict[str, str]:
    """The progress bar's numbers: the training episodes' mean steps and cleaned share, once an
    episode has ended (before that there is nothing to show, not ``nan``)."""
    out = {}
    if math.isfinite(stats.get("episode_steps", math.nan)):
        out["steps"] = f"{stats['episode_steps']:.1f}"
    if math.isfinite(stats.get("cleaned_all", math.nan)):
        out["cleaned"] = f"{stats['cleaned_all']:.2f}"
    return out


def bar_total(config: LoopConfig, state: LoopState) -> int:
    """The progress bar's total frames: ``config.frames``, or fewer where the episode budget will
    end the run first (the paper's 50,000 episodes take about 1.4M of the default 4M frames),
    projected from the frames an episode has taken so far, so the bar and its time left are true."""
    if config.episodes is None or state.episodes <= 0:
        return config.frames
    projected = math.ceil(state.frames * config.episodes / state.episodes)
    return max(state.frames, min(config.frames, projected))


def episodes_postfix(config: LoopConfig, state: LoopState) -> dict[str, str]:
    """The episodes ended against the episode budget, where there is one."""
    return {} if config.episodes is None else {"episodes": f"{state.episodes:,}/{config.episodes:,}"}


def _solved(check: GreedyCheck | None, config: LoopConfig, state: LoopState, metrics: dict[str, float]) -> bool:
    """Run the greedy check when one is due; whether it is the first solve (:mod:`components.training.reports.solved`)."""
    if check is None or config.eval_every <= 0 or state.iteration % config.eval_every:
        return False
    result = check(config.eval_max_steps)
    metrics.update(greedy_metrics(result))  # no greedy/steps for a capped check: the cap is no result
    return state.solved_at_s is None and check_solved(result, config.target_steps)


def _should_stop(config: LoopConfig, state: LoopState) -> bool:
    if state.frames >= config.frames:
        return True
    if config.episodes is not None and state.episodes >= config.episodes:
        return True
    if config.max_seconds is not None and state.wall_s >= config.max_seconds:
        return True
    return state.solved_at_s is not None and config.stops_when_solved


def loop_checkpoint(trainer: Trainer, state: LoopState) -> dict[str, Any]:
    """The loop's part of a checkpoint: trainer weights and optimiser, counters."""
    loop = asdict(state)
    return {"trainer": trainer.state_dict(), "loop": loop, "algo": trainer.algo,
            "policy_spec": trainer.policy_spec()}
