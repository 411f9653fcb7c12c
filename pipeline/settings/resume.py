"""``train.resume=true``: the run it continues, found and checked before any work.

The newest run of this run key in the store is looked up, its checkpoint folder locked (a
second resume of the same run stops here in one line), its checkpoint read, and its settings
and training maps compared with this command's (:mod:`components.training.run_state.resume`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mlflow.tracking import MlflowClient

from components.env.maps.grid_map import GridMap
from components.tracking.store import RUN_KEY_TAG, runs_with_tags
from components.training.run_state.checkpoint import load_latest, previous_path
from components.training.run_state.resume import OVERRIDE_KEY, ResumeRefused, check_resume
from components.training.run_state.run_lock import RunLock, RunLocked
from pipeline.settings.errors import ConfigError
from pipeline.settings.tracking import TrackingSettings
from pipeline.settings.train import TrainSettings

#: A training run's checkpoint file in its folder ``<train.checkpoint_dir>/<run key>/<run id>/``.
CHECKPOINT_FILE = "last.pt"


@dataclass(frozen=True, eq=False)
class ResumePoint:
    """The run a resume continues.

    Attributes:
        run_id: its MLflow run.
        checkpoint: its ``last.pt``.
        state: the checkpoint read (``last.pt``, or the previous one when it is damaged).
        changes: the setting changes ``train.resume_override=true`` let through.
        lock: the run folder's lock, held from now on by this process.
    """

    run_id: str
    checkpoint: Path
    state: Mapping[str, Any]
    changes: tuple[str, ...]
    lock: RunLock


def checkpoint_path(checkpoint_dir: Path, run_key: str, run_id: str) -> Path:
    """``<train.checkpoint_dir>/<run key>/<run id>/last.pt``."""
    return Path(checkpoint_dir) / run_key / run_id / CHECKPOINT_FILE


def _newest_run(tracking: TrackingSettings, train: TrainSettings, run_key: str) -> tuple[str, Path]:
    client = MlflowClient(tracking_uri=tracking.uri)
    exp = client.get_experiment_by_name(tracking.experiment)
    runs = [] if exp is None else runs_with_tags(client, exp.experiment_id, {RUN_KEY_TAG: run_key}, max_results=1)
    if not runs:
        raise ConfigError(f"train.resume: no earlier run {run_key!r} in {tracking.uri!r} (experiment "
                          f"{tracking.experiment!r}); run without train.resume=true to start one")
    run_id = runs[0].info.run_id
    path = checkpoint_path(train.checkpoint_dir, run_key, run_id)
    if not (path.is_file() or previous_path(path).is_file()):
        raise ConfigError(f"train.resume: run {runs[0].info.run_name!r} ({run_id}) has no checkpoint at "
                          f"{str(path)!r}; run without train.resume=true to start a new one")
    return run_id, path


def resume_point(tracking: TrackingSettings, train: TrainSettings, run_key: str, resolved: Mapping[str, Any],
                 maps: Sequence[GridMap]) -> ResumePoint:
    """The newest run of ``run_key``, locked, its checkpoint read and compared with this command.

    Raises:
        ConfigError: no such run or checkpoint, the run is in use, the checkpoint is not a
            training checkpoint, or it was trained with other settings (unless overridden).
    """
    run_id, path = _newest_run(tracking, train, run_key)
    try:
        lock = RunLock(path.parent)
    except RunLocked as err:
        raise ConfigError(f"train.resume: run {run_key!r} ({run_id}) is not free: {err}; wait for that "
                          "process to end") from err
    try:
        try:
            state, _ = load_latest(path)
        except (FileNotFoundError, ValueError) as err:
            raise ConfigError(f"train.resume: {err}; run without train.resume=true to start a new run") from err
        if not isinstance(state.get("loop"), dict) or "trainer" not in state:
            raise ConfigError(f"train.resume: {str(path)!r} is not a training checkpoint (no trainer or counters)")
        try:
            changes = check_resume(state, resolved, maps, train.resume_override)
        except ResumeRefused as err:
            raise ConfigError(f"train.resume: {err}") from err
    except BaseException:
        lock.release()
        raise
    return ResumePoint(run_id=run_id, checkpoint=path, state=state, changes=tuple(changes), lock=lock)


__all__ = ["OVERRIDE_KEY", "ResumePoint", "checkpoint_path", "resume_point"]
