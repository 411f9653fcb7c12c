"""A trial whose worker died: Optuna fails and retries it; this ends its MLflow runs too.

Optuna's heartbeat notices a RUNNING trial whose worker stopped beating (``kill -9``, a
lost machine): the next worker that starts a trial marks it FAIL and, through
``RetryHeartbeatStaleTrialCallback``, queues a copy with the same parameters. The dead
worker's MLflow runs would stay RUNNING for good; the wrapper here, called by the worker
that fails the trial, ends them FAILED with tags naming the retry (``retried_as``) and
logs one line.
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import optuna
from optuna.storages import RDBStorage

from components.tracking.study_runs import StudyRuns

log = logging.getLogger(__name__)
Callback = Callable[[optuna.Study, optuna.trial.FrozenTrial], None]


def retry_of(study: optuna.Study, number: int) -> int | None:
    """The number of the waiting trial that retries trial ``number`` (``None``: no retry queued)."""
    waiting = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,))
    found = [t.number for t in waiting if t.system_attrs.get("retry_history", [None])[-1] == number]
    return max(found) if found else None


class EndStaleRuns:
    """Optuna's stale-trial callback, then the failed trial's RUNNING MLflow runs ended FAILED."""

    def __init__(self, inner: Callback | None, runs: StudyRuns, parent: str, study: str) -> None:
        self.inner, self.runs, self.parent, self.study = inner, runs, parent, study

    def __call__(self, study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        if self.inner is not None:
            self.inner(study, trial)
        retry = retry_of(study, trial.number)
        label = trial.user_attrs.get("label", f"trial {trial.number}")
        tags = {"state": "FAIL", "error": "its worker stopped (no heartbeat)",
                "retried_as": f"trial {retry}" if retry is not None else "not retried (study.max_retry reached)"}
        ended = self.runs.end_trial_runs(self.parent, trial.number, "FAILED", tags, only_running=True)
        log.warning("study %s: trial %d (%s) lost its worker (no heartbeat): failed, %d MLflow run(s) ended FAILED, "
                    "%s", self.study, trial.number, label, len(ended),
                    f"retried as trial {retry}" if retry is not None else "not retried (study.max_retry reached)")


def watch_stale_trials(storage: RDBStorage, runs: StudyRuns, parent: str, study: str) -> None:
    """Make ``storage``'s stale-trial callback end the failed trial's MLflow runs as well."""
    inner = storage.heartbeat_stale_trial_callback
    if isinstance(inner, EndStaleRuns):
        inner = inner.inner
    storage.heartbeat_stale_trial_callback = EndStaleRuns(inner, runs, parent, study)
    storage.failed_trial_callback = storage.heartbeat_stale_trial_callback
