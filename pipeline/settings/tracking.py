"""The ``tracking`` section: which MLflow store and experiments, run names, tags, the model registry."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from omegaconf import DictConfig

from components.tracking.store import TrackingError, default_uri
from components.tracking.store_guard import check_store
from pipeline.settings.errors import ConfigError, boolean, mapping


@dataclass(frozen=True)
class TrackingSettings:
    """The ``tracking`` section (see ``pipeline/conf/config.yaml``).

    Attributes:
        uri: the store, made absolute (``tracking.uri``, else ``MLFLOW_TRACKING_URI``, else
            ``sqlite:///mlflow.db`` in the working folder).
        experiment: the training runs' experiment.
        run_suffix: appended to a training run's key.
        run_name: a training run's shown name instead of its key (None: the key).
        tags: more tags for the run.
        eval_experiment: the evaluation runs' experiment.
        artifacts: artefact root of new experiments (None: beside a local store).
        system_metrics: log CPU, memory and disk as ``system/*``.
        register_model: register each training run's policy in the model registry.
        register_untrained: register it even when the run learned nothing.
        model_prefix: the registered name's prefix.
    """

    uri: str
    experiment: str
    run_suffix: str
    run_name: str | None
    tags: Mapping[str, str]
    eval_experiment: str
    artifacts: str | None
    system_metrics: bool
    register_model: bool
    register_untrained: bool
    model_prefix: str


def extra_tags(value: object) -> dict[str, str]:
    """``tracking.tags`` as run tags; ConfigError unless it is a mapping."""
    return {str(k): str(v) for k, v in mapping(value, "tracking.tags", "{team: robots}").items()}


def load_tracking(t: DictConfig) -> TrackingSettings:
    """The checked ``tracking`` section (the store itself is opened by :func:`open_store`)."""
    return TrackingSettings(
        uri=default_uri(t.get("uri")), experiment=str(t.experiment), run_suffix=str(t.get("run_suffix") or ""),
        run_name=None if not t.get("run_name") else str(t.run_name),
        tags=extra_tags(t.get("tags")),
        eval_experiment=str(t.get("eval_experiment") or t.experiment),
        artifacts=None if t.get("artifacts") in (None, "") else str(t.artifacts),
        system_metrics=boolean(t.get("system_metrics", False), "tracking.system_metrics"),
        register_model=boolean(t.get("register_model", True), "tracking.register_model"),
        register_untrained=boolean(t.get("register_untrained", False), "tracking.register_untrained"),
        model_prefix=str(t.get("model_prefix") or "cleaning-robot"))


def open_store(tracking: TrackingSettings) -> str:
    """Open the tracking store before any work (a new SQLite store's tables are made here); its URI.

    Raises:
        ConfigError: a store that cannot be opened or written, in one line.
    """
    try:
        return check_store(tracking.uri)
    except TrackingError as err:
        raise ConfigError(str(err)) from err
