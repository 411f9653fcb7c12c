"""A training run's per-step metrics reach the store only together with a checkpoint.

After a kill, the store must hold exactly what one uninterrupted run would have logged. A
time-based flush used to send metrics past the last checkpoint; the resumed run then
trained those frames again with a lower episode count (``train/episodes`` went down, the
Fig. 9 x-axis stepped back) or skipped a step whose Fig. 9 point had not been sent yet.
MLflow cannot delete metric points, so instead every flush is a checkpoint:

1. metrics wait in memory (:meth:`CheckpointedMetrics.add`) until a flush is due
   (:meth:`~CheckpointedMetrics.due`: every ``FLUSH_EVERY_S`` or ``FLUSH_AT_VALUES``);
2. the checkpoint is written with the waiting points in it (:meth:`~CheckpointedMetrics.outbox`);
3. then they are sent (:meth:`~CheckpointedMetrics.send`).

A kill before step 2 loses points the resume logs again from the same checkpoint; a kill
between 2 and 3 leaves points in the checkpoint that the resume sends
(:meth:`~CheckpointedMetrics.replay`, skipping any that did arrive). The store never holds
a point past the newest checkpoint. Only when ``last.pt`` is damaged and the resume falls
back to ``last.prev.pt`` is the store ahead: then steps already stored are not sent again and
the episode count continues from the stored one, so no count goes down and no step repeats.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence

from mlflow.entities import Metric

from components.tracking.mlflow_run import FLUSH_AT_VALUES, FLUSH_EVERY_S, TrackedRun
from components.tracking.schema import EPISODES

#: A waiting point as a checkpoint holds it: (key, value, timestamp in ms, step, frames).
Point = tuple[str, float, int, int, int]


class CheckpointedMetrics:
    """The per-step metrics of ``tracker``'s run, sent only after the checkpoint that holds them.

    Args:
        tracker: the training run.
        skip_until: frames at or below which a point is not sent (the store already holds them).
    """

    def __init__(self, tracker: TrackedRun, skip_until: int = -1) -> None:
        self.tracker = tracker
        self.skip_until = skip_until
        self._pending: list[Point] = []
        self._sent_at = time.monotonic()

    def add(self, metrics: Mapping[str, float], step: int, at: int | None = None) -> None:
        """Queue ``metrics`` at ``step``; ``at`` is the frame count they belong to (default ``step``)."""
        frames = step if at is None else at
        if frames <= self.skip_until:
            return
        stamp = int(time.time() * 1000)
        self._pending.extend((k, float(v), stamp, int(step), int(frames)) for k, v in metrics.items())

    def due(self) -> bool:
        """Whether the waiting points should go now (with a checkpoint)."""
        return len(self._pending) >= FLUSH_AT_VALUES or time.monotonic() - self._sent_at >= FLUSH_EVERY_S

    def outbox(self) -> list[Point]:
        """The waiting points, for the checkpoint written before they are sent."""
        return list(self._pending)

    def send(self) -> None:
        """Send the waiting points (call after the checkpoint that holds them is on disk)."""
        self._log(self._pending)
        self._pending = []
        self._sent_at = time.monotonic()

    def replay(self, outbox: Sequence[Point]) -> int:
        """Send the points of a checkpoint's outbox the store does not hold yet; how many were sent."""
        client, run_id = self.tracker.client, self.tracker.run_id
        stored: dict[str, set[int]] = {}
        fresh = []
        for point in outbox:
            key, step = point[0], int(point[3])
            if key not in stored:
                stored[key] = {m.step for m in client.get_metric_history(run_id, key)}
            if step not in stored[key]:
                fresh.append(tuple(point))
        self._log(fresh)
        return len(fresh)

    def _log(self, points: Sequence[Point]) -> None:
        metrics = [Metric(k, v, stamp, step) for k, v, stamp, step, _ in points]
        for start in range(0, len(metrics), 1000):  # MLflow takes at most 1000 metrics a batch
            self.tracker.client.log_batch(self.tracker.run_id, metrics=metrics[start:start + 1000])


def stored_episodes(tracker: TrackedRun) -> int:
    """The running episode count the store holds at its last step (0: none)."""
    history = tracker.client.get_metric_history(tracker.run_id, EPISODES)
    return int(max(history, key=lambda m: m.step).value) if history else 0
