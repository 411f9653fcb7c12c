"""State the training loop keeps per env row, kept per worker when batches come one worker at a time."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

from tensordict import TensorDictBase

from components.training.collectors.worker_tag import WORKER_KEY
from components.training.elite_hold import EliteHold

T = TypeVar("T")


def worker_of(batch: TensorDictBase) -> int | None:
    """The worker whose env rows ``batch`` holds, or None: untagged (one collector) or
    joining several workers' rows (a sync batch)."""
    tag = batch.get(WORKER_KEY, None)
    if tag is None:
        return None
    low, high = int(tag.min()), int(tag.max())
    return low if low == high else None


class PerWorker(Generic[T]):
    """One ``T`` for each worker an asynchronous collector's batches come from.

    The ES hold and the episode returns follow env rows across batches; an async batch is
    one worker's rows, so each worker needs its own. Batches of no single worker (one
    collector, or a sync batch of every worker's rows) all share ``whole``.

    Args:
        make: a fresh ``T`` for a worker's batch of that many rows.
        whole: the ``T`` of batches that hold every row.
    """

    def __init__(self, make: Callable[[int], T], whole: T) -> None:
        self._make = make
        self.whole = whole
        self.workers: dict[int, T] = {}

    def __call__(self, batch: TensorDictBase) -> T:
        worker = worker_of(batch)
        if worker is None:
            return self.whole
        if worker not in self.workers:
            self.workers[worker] = self._make(int(batch.batch_size[0]))
        return self.workers[worker]


def hold_like(hold: EliteHold, n_envs: int) -> EliteHold:
    """A fresh ``EliteHold`` reading ``hold``'s keys, for ``n_envs`` rows."""
    done_key, truncated_key, terminated_key = hold.keys
    return EliteHold(n_envs, done_key=done_key, truncated_key=truncated_key, terminated_key=terminated_key)
