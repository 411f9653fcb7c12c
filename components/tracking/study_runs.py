"""MLflow runs of an Optuna study: one parent run a study, and under it the trials' runs.

Two levels only: the MLflow UI nests a run under the run named by its
``mlflow.parentRunId`` tag, so a study shows as one row (its description holds the
results table) that opens onto the runs of its trials: each seed's training run (tag
``study_role=train``) or, for a trial that trains nothing, one run of its own
(``study_role=trial``). Every run of a trial carries the tags ``study``, ``trial`` (its
number) and ``trial_name`` (``ablation-no_es-s0``). Every call goes through an
``MlflowClient`` by run id, never through MLflow's "active run", so a training run may be
active at the same time; several worker processes may write to the same parent through a
tracking server.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from mlflow.entities import Metric, Param, RunTag
from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from components.tracking.mlflow_run import flatten
from components.tracking.store import experiment_id

from components.tracking.tags import COMPARE_TAG, MAX_TAG, NOTE_TAG, PARENT_TAG, ROLE_TAG  # noqa: F401


class StudyRuns:
    """Parent and child runs of studies in one MLflow experiment.

    Args:
        uri: tracking URI (``sqlite:///mlflow.db``, or a server's ``http://host:port``).
        experiment: experiment name (created if missing, like every experiment of the project:
            artefacts beside a local store or under ``artifacts``; a concurrent creation is tolerated).
        artifacts: artefact root of a new experiment (``tracking.artifacts``).
        study: the study's name (the experiment's description names it).
    """

    def __init__(self, uri: str, experiment: str, artifacts: str | None = None, study: str = "") -> None:
        if not uri or not experiment:
            raise ValueError(f"expected a tracking URI and an experiment name, got {uri!r}, {experiment!r}")
        self.uri = uri
        self.client = MlflowClient(tracking_uri=uri)
        self.experiment_id = self._experiment(experiment, artifacts, study)

    def _experiment(self, name: str, artifacts: str | None, study: str) -> str:
        for _ in range(5):
            try:
                return experiment_id(self.client, name, self.uri, artifacts, kind="study", study=study)
            except MlflowException:  # another worker created it meanwhile, and it is not readable yet
                time.sleep(0.2)
        raise RuntimeError(f"could not create or find the MLflow experiment {name!r} at {self.uri}")

    def exists(self, run_id: str) -> bool:
        """Whether ``run_id`` is a live run of this experiment here."""
        try:
            run = self.client.get_run(run_id)
        except MlflowException:
            return False
        return run.info.experiment_id == self.experiment_id and run.info.lifecycle_stage == "active"

    def start_parent(self, study: str, params: Mapping[str, Any]) -> str:
        """A new parent run named ``study-<study>``, holding the study's settings as params."""
        run = self.client.create_run(self.experiment_id, run_name=f"study-{study}",
                                     tags={"study": study, ROLE_TAG: "parent",
                                           NOTE_TAG: f"study={study}: running; the results table comes "
                                                     "when a command of the study ends."})
        self.log_params(run.info.run_id, params)
        return run.info.run_id

    def start_trial_run(self, parent_id: str, tags: Mapping[str, str], params: Mapping[str, Any]) -> str:
        """A run of its own for a trial that trains nothing (named by its ``trial_name`` tag)."""
        run = self.client.create_run(self.experiment_id, run_name=str(tags["trial_name"]),
                                     tags={**tags, PARENT_TAG: parent_id, ROLE_TAG: "trial"})
        self.log_params(run.info.run_id, params)
        return run.info.run_id

    def trial_runs(self, parent_id: str, trial: int) -> list:
        """The runs of trial number ``trial`` under ``parent_id`` (its training runs or its own run)."""
        return self.client.search_runs([self.experiment_id],
                                       f"tags.`{PARENT_TAG}` = '{parent_id}' and tags.trial = '{int(trial)}'",
                                       max_results=1000, order_by=["attributes.start_time ASC"])

    def end_trial_runs(self, parent_id: str, trial: int, status: str, tags: Mapping[str, Any],
                       only_running: bool = False) -> list[str]:
        """Tag the trial's runs and end them with ``status``; their ids (``only_running``: RUNNING ones only)."""
        ended = []
        for run in self.trial_runs(parent_id, trial):
            if only_running and run.info.status != "RUNNING":
                continue
            self.set_tags(run.info.run_id, tags)
            self.finish(run.info.run_id, status)
            ended.append(run.info.run_id)
        return ended

    def reopen(self, run_id: str) -> None:
        self.client.update_run(run_id, status="RUNNING")

    def log_params(self, run_id: str, params: Mapping[str, Any]) -> None:
        flat = flatten(params)
        stored = self.client.get_run(run_id).data.params
        new = [Param(k, v) for k, v in flat.items() if k not in stored]
        for start in range(0, len(new), 100):
            self.client.log_batch(run_id, params=new[start:start + 100])

    def log_metrics(self, run_id: str, metrics: Mapping[str, float], step: int = 0) -> None:
        now = int(time.time() * 1000)
        batch = [Metric(k, float(v), now, step) for k, v in metrics.items() if v == v]  # NaN refused by some stores
        if batch:
            self.client.log_batch(run_id, metrics=batch)

    def set_tags(self, run_id: str, tags: Mapping[str, Any]) -> None:
        self.client.log_batch(run_id, tags=[RunTag(k, str(v)[:MAX_TAG]) for k, v in tags.items()])

    def log_artifact(self, run_id: str, path: str | Path, folder: str | None = None) -> None:
        if Path(path).exists():
            self.client.log_artifact(run_id, str(path), artifact_path=folder)

    def log_json(self, run_id: str, document: Any, name: str) -> None:
        self.client.log_text(run_id, json.dumps(document, indent=2, default=str), name)

    def finish(self, run_id: str, status: str = "FINISHED") -> None:
        self.client.set_terminated(run_id, status=status)

    def children(self, parent_id: str) -> list:
        """The runs under the parent, oldest first (for the summary, notebooks and tests)."""
        return self.client.search_runs([self.experiment_id], f"tags.`{PARENT_TAG}` = '{parent_id}'",
                                       max_results=10000, order_by=["attributes.start_time ASC"])
