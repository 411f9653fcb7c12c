"""MLflow runs of an Optuna study: one parent run a study, one nested child run a trial.

The MLflow UI nests a run under the run named by its ``mlflow.parentRunId`` tag, so a study
shows as one row that opens onto its trials (and each trial onto its seeds' training
runs). Every call goes through an ``MlflowClient`` by run id, never through MLflow's
"active run", so a training run may be active at the same time; several worker processes
may write to the same parent through a tracking server.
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

#: MLflow's tag that nests a run under another in the UI.
PARENT_TAG = "mlflow.parentRunId"


class StudyRuns:
    """Parent and child runs of studies in one MLflow experiment.

    Args:
        uri: tracking URI (``sqlite:///mlflow.db``, or a server's ``http://host:port``).
        experiment: experiment name (created if missing; a concurrent creation is tolerated).
    """

    def __init__(self, uri: str, experiment: str) -> None:
        if not uri or not experiment:
            raise ValueError(f"expected a tracking URI and an experiment name, got {uri!r}, {experiment!r}")
        self.uri = uri
        self.client = MlflowClient(tracking_uri=uri)
        self.experiment_id = self._experiment(experiment)

    def _experiment(self, name: str) -> str:
        for _ in range(5):
            found = self.client.get_experiment_by_name(name)
            if found is not None:
                return found.experiment_id
            try:
                return self.client.create_experiment(name)
            except MlflowException:  # another worker created it meanwhile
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
                                     tags={"study": study, "study_role": "parent"})
        self.log_params(run.info.run_id, params)
        return run.info.run_id

    def start_child(self, parent_id: str, study: str, trial: int, params: Mapping[str, Any]) -> str:
        """A trial's run ``<study>-t<trial>``, nested under ``parent_id``, with the trial's params."""
        run = self.client.create_run(self.experiment_id, run_name=f"{study}-t{trial}",
                                     tags={PARENT_TAG: parent_id, "study": study, "trial": str(trial),
                                           "study_role": "trial"})
        self.log_params(run.info.run_id, params)
        return run.info.run_id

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
        self.client.log_batch(run_id, tags=[RunTag(k, str(v)[:5000]) for k, v in tags.items()])

    def log_artifact(self, run_id: str, path: str | Path, folder: str | None = None) -> None:
        if Path(path).exists():
            self.client.log_artifact(run_id, str(path), artifact_path=folder)

    def log_json(self, run_id: str, document: Any, name: str) -> None:
        self.client.log_text(run_id, json.dumps(document, indent=2, default=str), name)

    def finish(self, run_id: str, status: str = "FINISHED") -> None:
        self.client.set_terminated(run_id, status=status)

    def children(self, parent_id: str) -> list:
        """The parent's trial runs (for notebooks and tests)."""
        return self.client.search_runs([self.experiment_id], f"tags.`{PARENT_TAG}` = '{parent_id}'",
                                       max_results=10000)
