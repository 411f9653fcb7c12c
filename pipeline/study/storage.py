"""The Optuna storage of a study: SQLite or PostgreSQL, with heartbeats and retries."""

from __future__ import annotations

import time
import warnings

import optuna
from optuna.storages import RDBStorage, RetryHeartbeatStaleTrialCallback

from pipeline.settings.errors import ConfigError
from pipeline.settings.study import StudySettings

#: Tries to open a storage whose tables another worker may be creating at the same moment.
SCHEMA_ATTEMPTS = 4


def open_storage(s: StudySettings) -> RDBStorage:
    """``study.storage`` as an ``RDBStorage`` that notices dead workers and retries their trials.

    A worker beats every ``study.heartbeat_s`` seconds while a trial runs; a RUNNING trial
    whose last beat is older than ``study.grace_s`` is failed by the next worker that
    starts a trial, and enqueued again with its parameters (at most ``study.max_retry``).
    """
    url, heartbeat, grace = s.storage, s.heartbeat_s, s.grace_s
    scheme = url.split(":", 1)[0].split("+", 1)[0]
    # SQLite: wait for the file lock instead of failing when another process writes.
    engine = {"connect_args": {"timeout": 60}} if scheme == "sqlite" else {"pool_pre_ping": True}
    for attempt in range(SCHEMA_ATTEMPTS):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # heartbeats: stable since 2.8
                retry = RetryHeartbeatStaleTrialCallback(max_retry=s.max_retry)
                return RDBStorage(url, engine_kwargs=engine, heartbeat_interval=heartbeat, grace_period=grace,
                                  heartbeat_stale_trial_callback=retry)
        except Exception as err:  # sqlalchemy's errors: a bad host, password or path
            # Workers that start together on a new database race to create Optuna's tables;
            # the losers see a duplicate-key error and find the tables there on a retry.
            if _schema_race(err) and attempt + 1 < SCHEMA_ATTEMPTS:
                time.sleep(0.5 * (attempt + 1))
                continue
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise ConfigError(f"study.storage: cannot open {url!r}: {first}") from err
    raise AssertionError("unreachable")  # pragma: no cover - the loop returns or raises


def _schema_race(err: Exception) -> bool:
    text = str(err).lower()
    return "duplicate key" in text or "already exists" in text


def open_study(storage: RDBStorage, name: str, direction: str) -> tuple[optuna.Study, bool]:
    """Create the study, or load it if it exists; also says whether this call created it.

    Creation is atomic in the database, so among workers starting together exactly one
    creates the study (and its MLflow parent run); the others load it.
    """
    try:
        return optuna.create_study(storage=storage, study_name=name, direction=direction), True
    except optuna.exceptions.DuplicatedStudyError:
        return optuna.load_study(study_name=name, storage=storage), False
