"""Collection by several workers, each stepping its own batched env: TorchRL's collectors.

``sync`` and ``async`` run ``torchrl.collectors.Collector(..., num_collectors=N, sync=...)``
(worker processes, weights through shared memory); ``ray`` runs the same collector on a
Ray cluster (``backend="ray"``: one Ray actor a worker, weights through Ray's object store).
:class:`ParallelCollection` is what the training loop iterates: it yields the workers'
batches, and when the loop asks for the next one (the update is done) it bumps the policy's
version and sends the new weights to every worker (TorchRL's weight sync schemes).
"""

from __future__ import annotations

import os
import queue
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from torchrl.weight_update import SharedMemWeightSyncScheme

from components.training.collectors.versioned_policy import VERSION_KEY, VersionedPolicy
from components.training.collectors.worker_tag import WORKER_KEY

#: ``train.collector``'s values: one process (the loop's own Collector), worker processes
#: that all finish a batch before the update (sync) or hand theirs over as each is done
#: (async), or Ray actors.
MODES = ("single", "sync", "async", "ray")


class CollectorFailed(RuntimeError):
    """A collector worker died or stopped answering: the run stops, its checkpoint resumes it."""


@dataclass(frozen=True)
class ParallelConfig:
    """How the workers collect.

    Args:
        mode: ``sync``, ``async`` or ``ray`` (``single`` needs no workers).
        workers: how many workers, each with its own env.
        ray_address: the Ray cluster to join (``None``: start a local Ray for this run).
        ray_sync: on Ray, wait for every worker's batch before the update (as ``sync``);
            False hands each worker's batch over as it comes (as ``async``).
        ray_cpus: CPUs a Ray worker asks the cluster for.
    """

    mode: str
    workers: int
    ray_address: str | None = None
    ray_sync: bool = False
    ray_cpus: float = 1.0

    def __post_init__(self) -> None:
        if self.mode not in MODES[1:]:
            raise ValueError(f"mode: expected one of {list(MODES[1:])}, got {self.mode!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers: expected a positive integer, got {self.workers!r}")

    @property
    def synchronous(self) -> bool:
        return self.mode == "sync" or (self.mode == "ray" and self.ray_sync)


def worker_frames(config: ParallelConfig, frames_per_batch: int) -> int:
    """Frames one worker collects for one batch: a share of the update's batch when the
    workers' batches are joined (sync), the whole batch when each is learned alone (async)."""
    if not config.synchronous:
        return frames_per_batch
    if frames_per_batch % config.workers:
        raise ValueError(f"frames_per_batch: expected a multiple of the {config.workers} workers, "
                         f"got {frames_per_batch}")
    return frames_per_batch // config.workers


def make_collector(env_fns: Sequence[Callable[[], EnvBase]], policy: VersionedPolicy, frames_per_batch: int,
                   config: ParallelConfig) -> Collector:
    """TorchRL's collector over one env factory a worker (picklable: a worker builds its own env);
    ``frames_per_batch`` is the update's batch (:func:`worker_frames` says each worker's share)."""
    if len(env_fns) != config.workers:
        raise ValueError(f"env_fns: expected one env factory a worker ({config.workers}), got {len(env_fns)}")
    # An endless collector: TorchRL's Ray backend reads total_frames=-1 literally (no batch at all).
    common = dict(frames_per_batch=frames_per_batch, total_frames=sys.maxsize, num_collectors=config.workers,
                  sync=config.synchronous)
    if config.mode != "ray":
        # num_threads: the learner's own count (TorchRL would lower it to cores - workers; the
        # loop sets its threads per phase anyway). cat_results=0: a sync batch is [N, T] as
        # the single collector's, each worker's env rows after the previous worker's.
        scheme = CheckedSharedMemScheme()
        collector = Collector(list(env_fns), policy, device="cpu", auto_register_policy_transforms=False,
                              num_threads=torch.get_num_threads(), num_sub_threads=1,
                              cat_results=0 if config.synchronous else None,
                              weight_sync_schemes={"policy": scheme}, **common)
        scheme.check = lambda: _check_alive(collector.procs)
        return collector
    return Collector(list(env_fns), policy, backend="ray", backend_options=_ray_options(config), **common)


class CheckedSharedMemScheme(SharedMemWeightSyncScheme):
    """TorchRL's shared-memory weight sync, whose wait for the workers to apply the weights
    gives up on a worker that died (TorchRL's waits for its acknowledgment forever).

    ``check`` (set once the workers run) raises :class:`CollectorFailed` for a dead worker.
    """

    def __init__(self) -> None:
        super().__init__(sync=False)  # the acknowledgments are awaited below, checking the workers
        self.check: Callable[[], None] | None = None

    def send(self, weights: Any = None, worker_ids: int | list[int] | None = None) -> None:
        if self.check is not None:
            self.check()
        super().send(weights, worker_ids=worker_ids)
        targets = list(self._ack_queues) if worker_ids is None else \
            [worker_ids] if isinstance(worker_ids, int) else list(worker_ids)
        for worker in targets:
            while True:
                try:
                    self._ack_queues[worker].get(timeout=1.0)
                    break
                except queue.Empty:
                    if self.check is not None:
                        self.check()

    def __getstate__(self) -> dict:
        return {**super().__getstate__(), "check": None}  # the learner's check stays with the learner


def _check_alive(procs: Sequence[Any]) -> None:
    dead = [f"worker {i} (exit code {p.exitcode})" for i, p in enumerate(procs) if not p.is_alive()]
    if dead:
        raise CollectorFailed(f"a collector worker failed: {', '.join(dead)} died; the run's last checkpoint "
                              "resumes it")


def _ray_options(config: ParallelConfig) -> dict:
    import ray  # the optional extra: pip install -e '.[ray]'

    init = {"address": config.ray_address, "ignore_reinit_error": True, "log_to_driver": False,
            "include_dashboard": False}
    if config.ray_address is None:  # a local Ray sized to fit the workers, whatever the cores
        init["num_cpus"] = max(os.cpu_count() or 1, int(config.workers * config.ray_cpus + 0.999))
    if not ray.is_initialized():
        ray.init(**init)
    return {"collector_class": Collector, "remote_configs": {"num_cpus": config.ray_cpus},
            "collector_kwargs": {"device": "cpu", "auto_register_policy_transforms": False}}


class ParallelCollection:
    """The loop's view of a multi-worker collector: batches in, weights out after every update.

    Iterating yields ``[N, T]`` batches (a sync batch joins every worker's rows; an async
    one is one worker's, tagged by ``WORKER_KEY``). After each batch is used (the loop asks
    for the next one), the policy's version is bumped and its weights sent to the workers.

    ``metrics`` holds the last batch's ``collect/policy_lag_mean`` and ``_max`` (updates
    between the weights that collected it and the learner's: 0 in sync mode) and
    ``collect/wait_s`` (seconds the learner waited for it). A worker that dies raises
    :class:`CollectorFailed` (one line) from the iteration instead of hanging.

    Args:
        collector: the TorchRL collector (:func:`make_collector`).
        policy: its :class:`VersionedPolicy` (the learner's side).
    """

    def __init__(self, collector: Collector, policy: VersionedPolicy, *, owns_ray: bool = False) -> None:
        self.collector = collector
        self.policy = policy
        self.metrics: dict[str, float] = {}
        self._owns_ray = owns_ray
        self._send()  # the workers start from the learner's weights (Ray's scheme needs a first send)

    @classmethod
    def start(cls, env_fns: Sequence[Callable[[], EnvBase]], policy: VersionedPolicy, frames_per_batch: int,
              config: ParallelConfig) -> ParallelCollection:
        """Start the workers (``make_collector``); a local Ray started here stops with them."""
        owns_ray = config.mode == "ray" and not _ray_running()
        try:
            worker_frames(config, frames_per_batch)  # TorchRL shares a sync batch out among the workers itself
            collector = make_collector(env_fns, policy, frames_per_batch, config)
            return cls(collector, policy, owns_ray=owns_ray)
        except CollectorFailed:
            raise
        except Exception as err:  # noqa: BLE001 - a worker that could not start
            if owns_ray:
                _stop_ray()
            raise CollectorFailed(f"the collector workers did not start: {_line(err)}; the run's last checkpoint "
                                  "resumes it") from err

    def _send(self) -> None:
        try:
            self.collector.update_policy_weights_()
        except CollectorFailed:
            raise
        except Exception as err:  # noqa: BLE001 - a dead worker, whatever the backend says
            raise CollectorFailed(f"sending the weights to the collector workers failed: {_line(err)}") from err

    def __iter__(self) -> Iterator[TensorDictBase]:
        batches = iter(self.collector)
        while True:
            start = time.perf_counter()
            try:
                batch = next(batches)
            except StopIteration:
                return
            except Exception as err:  # noqa: BLE001 - see _send
                raise CollectorFailed(f"a collector worker failed: {_line(err)}; the run's last checkpoint resumes it") from err
            if batch.batch_dims == 3:  # Ray's sync batch: [workers, N / workers, T]
                batch = batch.reshape(-1, batch.shape[-1])
            self.metrics = self._lag(batch, time.perf_counter() - start)
            yield batch
            self.policy.bump()
            self._send()

    def _lag(self, batch: TensorDictBase, wait_s: float) -> dict[str, float]:
        lag = (self.policy.version - batch.get(VERSION_KEY)).float()
        out = {"collect/policy_lag_mean": lag.mean().item(), "collect/policy_lag_max": lag.max().item(),
               "collect/wait_s": wait_s}
        if WORKER_KEY in batch.keys():
            out["collect/worker"] = float(batch.get(WORKER_KEY).reshape(-1)[0])
        return out

    def shutdown(self) -> None:
        """Stop the workers; never raises (a dead worker is what may have stopped the run)."""
        try:
            self.collector.shutdown()
        except Exception:  # noqa: BLE001
            pass
        if self._owns_ray:
            _stop_ray()


def _ray_running() -> bool:
    try:
        import ray
    except ImportError:
        return False
    return ray.is_initialized()


def _stop_ray() -> None:
    import ray

    ray.shutdown()


def _line(err: BaseException, limit: int = 300) -> str:
    text = " ".join(str(err).split()) or type(err).__name__
    return text if len(text) <= limit else text[:limit - 3] + "..."
