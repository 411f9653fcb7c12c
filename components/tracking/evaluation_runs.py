"""Evaluation results as MLflow runs: one run per room, a child run per planner.

A room's run (tag ``kind=room``) holds the params, ``results.json``, the table and the
pictures; each planner's child run (tag ``kind=planner``, tags ``map`` and ``planner``)
holds ``eval/<field>`` metrics (:mod:`components.tracking.schema`) and its picture. So
"which planner cleans room X best" is the runs table filtered by
``tags.map = 'X' and tags.kind = 'planner'`` and sorted by ``eval/coverage`` or
``eval/distance_m``.

An evaluation with the same ``key`` (a hash of the room, the planners' settings, the
episodes, the cap and the seed) is logged once: :func:`log_evaluation` returns the stored
one, so training runs link to the same baseline runs instead of copying them.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mlflow.entities import Metric, Param, RunTag
from mlflow.tracking import MlflowClient

from components.tracking.mlflow_run import flatten
from components.tracking.schema import planner_metrics
from components.tracking.store import RUN_KEY_TAG, experiment_id, runs_with_tags, unique_run_name
from components.tracking.tags import MAX_TAG, NOTE_TAG

KEY_TAG, KIND_TAG, PARENT_TAG = "eval_key", "kind", "mlflow.parentRunId"
#: Where an evaluation comes from: ``baselines`` (a training run's) or ``evaluate`` (``task=evaluate``).
SOURCE_TAG = "source"


@dataclass
class EvaluationRuns:
    """Where an evaluation was logged: the room's run and one child run per planner."""

    experiment_id: str
    run_id: str
    planners: dict[str, str] = field(default_factory=dict)
    reused: bool = False


def evaluation_key(parts: Mapping[str, Any]) -> str:
    """A short stable hash of everything that decides an evaluation's numbers."""
    text = json.dumps(parts, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def find_evaluation(client: MlflowClient, experiment: str, key: str) -> EvaluationRuns | None:
    """The finished room run logged with ``key`` and its planner children, if any."""
    rooms = runs_with_tags(client, experiment, {KEY_TAG: key, KIND_TAG: "room"}, finished=True, max_results=1)
    if not rooms:
        return None
    parent = rooms[0].info.run_id
    children = runs_with_tags(client, experiment, {PARENT_TAG: parent, KIND_TAG: "planner"}, max_results=1000)
    return EvaluationRuns(experiment, parent, {c.data.tags["planner"]: c.info.run_id for c in children}, True)


def log_run(client: MlflowClient, experiment: str, name: str, tags: Mapping[str, Any],
             params: Mapping[str, Any], metrics: Mapping[str, float], files: list[tuple[Path, str | None]],
             parent: str | None = None, finish: bool = True, start_time: int | None = None,
             description: str | None = None) -> str:
    """Log one finished run through the client (no active run touched); returns its id.

    ``files`` are ``(path, artefact folder)`` pairs; ``parent`` nests the run; ``finish``
    False leaves it RUNNING (the caller terminates it). ``start_time`` (ms since the epoch:
    when the work began) makes the run's duration the work's, not the logging's;
    ``description`` is its Markdown description.
    """
    all_tags = {k: str(v) for k, v in tags.items()}
    if parent is not None:
        all_tags[PARENT_TAG] = parent
    if description:
        all_tags[NOTE_TAG] = description[:MAX_TAG]
    run = client.create_run(experiment, run_name=name, tags=all_tags, start_time=start_time)
    run_id = run.info.run_id
    try:
        flat, now = flatten(params), int(time.time() * 1000)
        client.log_batch(run_id, metrics=[Metric(k, float(v), now, 0) for k, v in metrics.items()],
                         params=[Param(k, v) for k, v in flat.items()], tags=[])
        for path, folder in files:
            if path.is_file():
                client.log_artifact(run_id, str(path), artifact_path=folder)
    except BaseException:
        client.set_terminated(run_id, "FAILED")
        raise
    if finish:
        client.set_terminated(run_id, "FINISHED")
    return run_id


def log_evaluation(uri: str, experiment: str, doc: Mapping[str, Any], *, name: str,
                   tags: Mapping[str, Any] | None = None, params: Mapping[str, Any] | None = None,
                   planner_params: Mapping[str, Mapping[str, Any]] | None = None, key: str | None = None,
                   files: list[Path] | None = None, pictures: Mapping[str, Path] | None = None,
                   extra_metrics: Mapping[str, Mapping[str, float]] | None = None,
                   parent_run_id: str | None = None, artifacts: str | None = None, start_time: int | None = None,
                   description: str | None = None) -> EvaluationRuns:
    """Log a results document (one room) as a room run with a child run per planner.

    Args:
        uri: tracking URI.
        experiment: experiment name (created when missing).
        doc: the results document of one room.
        name: the room run's name, made unique with ``-r2``, ... (children: ``<source>-<planner>-<map>``,
            ``source`` the tag of that name in ``tags``, if any).
        tags: tags of the room run and of every child (task, seed, ...).
        params: params of the room run (episodes, cap, env settings).
        planner_params: per planner, its own settings (logged in its child).
        key: :func:`evaluation_key` of this evaluation; a finished run with it is reused.
        files: artefacts of the room run (``results.json``, the table).
        pictures: per planner, its picture (logged in the room run under ``pictures/`` and in its child).
        extra_metrics: per planner, more metrics for its child (e.g. a suite's aggregates).
        parent_run_id: nest the room run under this run (a suite, a study).
        artifacts: artefact root of a new experiment.
        start_time: when the evaluation began (ms since the epoch): the room run's duration is then true.
        description: the room run's description (Markdown: its table).
    """
    client = MlflowClient(tracking_uri=uri)
    exp = experiment_id(client, experiment, uri, artifacts, kind="evaluate")
    if key is not None:
        found = find_evaluation(client, exp, key)
        if found is not None:
            return found
    room = str(doc["map"])
    base_tags = {**(tags or {}), "map": room, **({KEY_TAG: key} if key else {})}
    pictures = dict(pictures or {})
    room_files = [(Path(f), None) for f in files or []] + [(p, "pictures") for p in pictures.values()]
    room_tags = {**base_tags, KIND_TAG: "room", RUN_KEY_TAG: name}
    parent = log_run(client, exp, unique_run_name(client, exp, name), room_tags, params or {}, {}, room_files,
                     parent_run_id, finish=False, start_time=start_time, description=description)
    children = {}
    try:  # the room run finishes last, so a stored FINISHED room run has all its children
        for entry in doc["planners"]:
            planner = str(entry["planner"])
            metrics = {**planner_metrics(doc, planner), **((extra_metrics or {}).get(planner, {}))}
            files_of = [(pictures[planner], None)] if planner in pictures else []
            source = f"{base_tags[SOURCE_TAG]}-" if SOURCE_TAG in base_tags else ""
            children[planner] = log_run(client, exp, f"{source}{planner}-{Path(room).stem}",
                                         {**base_tags, KIND_TAG: "planner", "planner": planner},
                                         (planner_params or {}).get(planner, {}), metrics, files_of, parent)
    except BaseException:
        client.set_terminated(parent, "FAILED")
        raise
    client.set_terminated(parent, "FINISHED")
    return EvaluationRuns(exp, parent, children)
