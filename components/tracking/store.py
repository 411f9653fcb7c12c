"""The tracking store: its URI, experiments whose artefacts live beside it, unique run names, look-ups.

MLflow puts a new experiment's artefacts under ``./mlruns`` of whatever folder the process
runs in, wherever the store is. Experiments made here keep them beside a local store
(``sqlite:///dir/mlflow.db`` -> ``dir/mlartifacts/<experiment>``), or under an explicit
root (``tracking.artifacts``); a server (``http://...``) keeps its own default.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from urllib.parse import urlparse

from mlflow.entities import Run
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from components.tracking.links import run_page_url
from components.tracking.views import describe, hide_empty_default

#: MLflow 3.18 refuses file stores unless told; SQLite is the embedded default.
DEFAULT_URI = "sqlite:///mlflow.db"
#: Folder beside a local store that holds its artefacts (what ``mlflow server`` calls it too).
ARTIFACTS_FOLDER = "mlartifacts"
#: Experiment tag that opens the MLflow 3 UI in its model-training view, not the GenAI one.
KIND_TAG, KIND_TRAINING = "mlflow.experimentKind", "custom_model_development"
#: Run tag holding the run name without its ``-rN`` suffix (what ``train.resume`` looks up).
RUN_KEY_TAG = "run_key"
#: Run tag holding a chosen name (``tracking.run_name``) without its ``-rN`` suffix.
NAME_TAG = "run_name_base"


def local_store_dir(uri: str) -> Path | None:
    """The folder of a local store (SQLite file or ``file:`` folder), ``None`` for a server."""
    parsed = urlparse(uri)
    if parsed.scheme == "sqlite":
        path = uri.split(":///", 1)[1] if ":///" in uri else ""
        return Path(path).resolve().parent if path and path != ":memory:" else None
    return None  # a file store keeps its artefacts inside itself; a server has its own default


def artifact_location(uri: str, experiment: str, artifacts: str | None = None) -> str | None:
    """Where a new experiment's artefacts go: ``artifacts/<experiment>``, else beside a local store.

    Args:
        uri: the tracking URI.
        experiment: the experiment's name (a folder name is made of it).
        artifacts: an explicit artefact root (a folder or a URI such as ``s3://bucket/x``).
    """
    folder = re.sub(r"[^A-Za-z0-9._-]+", "_", experiment)
    if artifacts:
        if "://" in artifacts:
            return f"{artifacts.rstrip('/')}/{folder}"
        return (Path(artifacts).resolve() / folder).as_uri()
    store = local_store_dir(uri)
    return None if store is None else (store / ARTIFACTS_FOLDER / folder).as_uri()


def experiment_id(client: MlflowClient, name: str, uri: str, artifacts: str | None = None, kind: str | None = None,
                  study: str = "") -> str:
    """The id of experiment ``name``, created (model-training view, artefacts beside the store) if new.

    ``kind`` (``train``, ``evaluate``, ``study``; ``study``: the study's name) gives the
    experiment its description where it has none, and a new experiment removes an empty
    "Default" (:mod:`components.tracking.views`).
    """
    if not name:
        raise ValueError(f"tracking.experiment: expected an experiment name, got {name!r}")
    found = client.get_experiment_by_name(name)
    if found is None:
        try:
            created = client.create_experiment(name, artifact_location=artifact_location(uri, name, artifacts),
                                               tags={KIND_TAG: KIND_TRAINING})
        except MlflowException:  # another process created it in between
            found = client.get_experiment_by_name(name)
            if found is None:
                raise
        else:
            hide_empty_default(client)
            found = client.get_experiment(created)
    if kind is not None:
        describe(client, found.experiment_id, kind, found.tags, study)
    return found.experiment_id


def _quote(value: str) -> str:
    return "'" + value.replace("'", "\\'") + "'"


def runs_with_tags(client: MlflowClient, experiment: str, tags: dict[str, str], *, finished: bool = False,
                   max_results: int = 100) -> list[Run]:
    """Runs of ``experiment`` (an id) carrying all ``tags``, newest first."""
    clauses = [f"tags.`{k}` = {_quote(str(v))}" for k, v in tags.items()]
    if finished:
        clauses.append("attributes.status = 'FINISHED'")
    return client.search_runs([experiment], " and ".join(clauses), max_results=max_results,
                              order_by=["attributes.start_time DESC"])


def unique_run_name(client: MlflowClient, experiment: str, base: str, tag: str = RUN_KEY_TAG) -> str:
    """``base`` for the first run whose ``tag`` is ``base`` in ``experiment``, then ``base-r2``, ``base-r3``, ..."""
    earlier = runs_with_tags(client, experiment, {tag: base}, max_results=1000)
    names = {r.info.run_name for r in earlier}
    if base not in names:
        return base
    n = len(earlier) + 1
    while f"{base}-r{n}" in names:
        n += 1
    return f"{base}-r{n}"


def run_url(experiment: str, run_id: str) -> str:
    """A run's page, relative to the UI's root, in the model-training view (see :mod:`components.tracking.links`)."""
    return run_page_url(experiment, run_id)


class TrackingError(ValueError):
    """A tracking store that cannot be opened, or a run to resume that it does not hold."""


def store_error(uri: str, err: Exception) -> TrackingError:
    """The one-line error for a tracking store MLflow cannot open (``err`` its reason)."""
    return TrackingError(f"tracking.uri: expected an MLflow store such as {DEFAULT_URI!r} (a SQLite file) "
                         f"or an http(s):// server, got {uri!r} ({_gist(err)})")


def _gist(err: Exception) -> str:
    """The first sentence of an MLflow error, on one line."""
    text = " ".join(str(err).split())
    return text.split(". ")[0][:200]


def default_uri(uri: str | None) -> str:
    """The tracking URI to use: the given one, ``MLFLOW_TRACKING_URI``, or local SQLite.

    A relative SQLite path is made absolute against the working directory now. MLflow caches
    one store (and its open connections) per URI string, so ``sqlite:///mlflow.db`` used from
    two working directories in one process would write to the first directory's file.
    """
    return absolute_sqlite(uri or os.environ.get("MLFLOW_TRACKING_URI") or DEFAULT_URI)


def absolute_sqlite(uri: str) -> str:
    """``sqlite:///rel/path.db`` as ``sqlite:////abs/rel/path.db``; any other URI unchanged."""
    prefix = "sqlite:///"
    if not uri.startswith(prefix):
        return uri
    path, sep, query = uri[len(prefix):].partition("?")
    if path in ("", ":memory:") or path.startswith("/"):
        return uri
    return f"{prefix}{Path(path).absolute()}{sep}{query}"
