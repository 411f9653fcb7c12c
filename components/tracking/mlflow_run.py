"""An MLflow run built on TorchRL's ``MLFlowLogger``, that a resumed training continues.

TorchRL's logger always starts a new run; ``TrackedRun`` starts one with a name and tags
(variant, algo, map, seed) for the MLflow UI's compare view, or reattaches to an existing
run by id. After a crash, metrics logged past the last checkpoint are already in the
store: a resumed run skips every step at or below the last one stored, so nothing is
logged twice and nothing logged is lost; final (step-less) metrics a crashed attempt
already stored are not logged again either.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import mlflow
from mlflow.entities import Metric
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient
from torchrl.record.loggers.mlflow import MLFlowLogger

# The store's URI helpers live in the light store module (pipeline.ui needs no torch); kept importable here.
from components.tracking.store import (DEFAULT_URI, TrackingError, absolute_sqlite, default_uri,  # noqa: F401
                                       experiment_id, store_error)

#: Metric whose history tells how far a run got (every iteration logs it).
PROGRESS_METRIC = "perf/frames_per_s"
#: Per-step metrics wait in memory this long (or up to this many values) and then go in
#: one ``log_batch`` call: a store write per training iteration cost ~8% of training time.
FLUSH_EVERY_S = 5.0
FLUSH_AT_VALUES = 900  # MLflow takes at most 1000 metrics per batch


class _RunLogger(MLFlowLogger):
    """``MLFlowLogger`` that starts a named, tagged run (optionally nested) or reattaches to one by id."""

    def __init__(self, exp_name: str, tracking_uri: str, run_name: str, tags: dict[str, str],
                 run_id: str | None, options: dict[str, Any]) -> None:
        self._run_name, self._run_tags, self._run_id, self._options = run_name, tags, run_id, options
        super().__init__(exp_name, tracking_uri)

    def _create_experiment(self) -> mlflow.ActiveRun:
        parent, active = self._options.get("parent_run_id"), mlflow.active_run()
        # Nested under the active run (a study's) when it is the parent; any other active run ends.
        nested = active is not None and parent is not None and active.info.run_id == parent
        if active is not None and not nested:
            mlflow.end_run()
        system = self._options.get("system_metrics", False)
        if self._run_id is not None:
            run = mlflow.start_run(run_id=self._run_id, nested=nested, log_system_metrics=system)
            self.id = run.info.experiment_id
            return run
        self.id = experiment_id(MlflowClient(self.log_dir), self._mlflow_kwargs["name"], self.log_dir,
                                self._options.get("artifacts"), kind="train")
        return mlflow.start_run(experiment_id=self.id, run_name=self._run_name, tags=self._run_tags, nested=nested,
                                parent_run_id=parent, description=self._options.get("description"),
                                log_system_metrics=system)

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        # One batched write, not one per metric (TorchRL's loop of log_metric calls).
        mlflow.log_metrics({k: float(v) for k, v in metrics.items()}, step=step)


def flatten(params: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": "1"}``; lists become their string form."""
    out: dict[str, str] = {}
    for key, value in params.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, f"{name}."))
        else:
            out[name] = str(value)[:6000]
    return out


class TrackedRun:
    """One MLflow run: params, per-step metrics, artefacts, the model, and resume.

    Args:
        uri: tracking URI (``sqlite:///mlflow.db`` by default; a server's http URI).
        experiment: experiment name (created in the model-training view, artefacts beside a
            local store, see :mod:`components.tracking.store`).
        run_name: human-readable run name (e.g. ``ppo-all-empty5x5-s0``).
        tags: tags for filtering and comparing (variant, algo, map, seed).
        run_id: reattach to this run (resume) instead of starting a new one.
        parent_run_id: start the run nested under this one (a study's trial, a room's planner).
        artifacts: artefact root of a new experiment (``None``: beside a local store).
        description: the run's description (Markdown, shown on its page).
        system_metrics: sample CPU, memory and disk as ``system/*`` metrics every 10 s.

    Raises:
        TrackingError: the store cannot be opened (an unknown scheme, an unreachable
            server), or it holds no run ``run_id``.
    """

    def __init__(self, uri: str, experiment: str, run_name: str, tags: Mapping[str, Any] | None = None,
                 run_id: str | None = None, *, parent_run_id: str | None = None, artifacts: str | None = None,
                 description: str | None = None, system_metrics: bool = False) -> None:
        if not uri or not isinstance(uri, str):
            raise TrackingError(f"tracking.uri: expected a tracking URI such as {DEFAULT_URI!r}, got {uri!r}")
        self.uri = uri
        options = {"parent_run_id": parent_run_id, "artifacts": artifacts, "description": description,
                   "system_metrics": bool(system_metrics)}
        try:
            self.client = MlflowClient(tracking_uri=uri)
            if run_id is not None:
                self._check_run(run_id)
            self.logger = _RunLogger(experiment, uri, run_name, {k: str(v) for k, v in (tags or {}).items()},
                                     run_id, options)
        except MlflowException as err:
            raise store_error(uri, err) from err
        self.run_id: str = self.logger.experiment.info.run_id
        self.experiment_id: str = self.logger.experiment.info.experiment_id
        self.run_name: str = self.logger.experiment.info.run_name
        self.resumed_after = self._last_logged_step() if run_id is not None else -1
        self.reattached = run_id is not None
        self._pending: list[Metric] = []
        self._flushed_at = time.monotonic()
        self._stored_final: set[str] = set(self.client.get_run(self.run_id).data.metrics) if run_id else set()

    def _check_run(self, run_id: str) -> None:
        try:
            self.client.get_run(run_id)
        except MlflowException as err:
            if err.error_code != "RESOURCE_DOES_NOT_EXIST":
                raise
            raise TrackingError(f"tracking.uri: the run to resume ({run_id}) is not in the store {self.uri!r}; "
                                "expected the tracking.uri the run was started with") from err

    def _last_logged_step(self) -> int:
        history = self.client.get_metric_history(self.run_id, PROGRESS_METRIC)
        return max((m.step for m in history), default=-1)

    def log_params(self, params: Mapping[str, Any]) -> None:
        """Log flattened params; on resume, params already stored are not sent again (MLflow refuses
        a changed value, e.g. ``train.max_seconds``, which a resume may change), even when the run
        was stopped before its first metrics."""
        flat = flatten(params)
        if self.reattached:
            stored = self.client.get_run(self.run_id).data.params
            flat = {k: v for k, v in flat.items() if k not in stored}
        if flat:
            self.logger.log_hparams(flat)

    def log_metrics(self, metrics: Mapping[str, float], step: int, at: int | None = None) -> None:
        """Log metrics at ``step`` unless a crashed attempt already logged that point.

        Args:
            metrics: name -> value.
            step: the x value (frames, or an episode count for ``episodes/*``).
            at: the frame count this point belongs to (default ``step``), which decides
                whether a resumed run logged it already.

        They are sent in batches (every few seconds, at ``flush()`` and ``finish()``); the
        training loop flushes before every checkpoint, so a resume never misses a point.
        """
        if (step if at is None else at) <= self.resumed_after or not metrics:
            return
        stamp = int(time.time() * 1000)
        self._pending.extend(Metric(k, float(v), stamp, int(step)) for k, v in metrics.items())
        if len(self._pending) >= FLUSH_AT_VALUES or time.monotonic() - self._flushed_at >= FLUSH_EVERY_S:
            self.flush()

    def flush(self) -> None:
        """Send the metrics still waiting (one ``log_batch`` per 1000 values)."""
        pending, self._pending = self._pending, []
        for start in range(0, len(pending), 1000):
            self.client.log_batch(self.run_id, metrics=pending[start:start + 1000])
        self._flushed_at = time.monotonic()

    def log_summary(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        """End-of-run metrics (one value each), at ``step`` (the final frame count) when given; on
        resume, metrics the crashed attempt already stored are skipped (each would otherwise
        appear twice)."""
        fresh = {k: float(v) for k, v in metrics.items() if k not in self._stored_final}
        if fresh:
            mlflow.log_metrics(fresh, step=step)
            self._stored_final.update(fresh)

    def log_artifact(self, path: str | Path, folder: str | None = None) -> None:
        if Path(path).exists():
            mlflow.log_artifact(str(path), artifact_path=folder)

    def set_tags(self, tags: Mapping[str, Any]) -> None:
        mlflow.set_tags({k: str(v) for k, v in tags.items()})

    def finish(self, status: str = "FINISHED") -> None:
        self.flush()
        if mlflow.active_run() is not None:
            mlflow.end_run(status=status)
