"""A suite evaluation as MLflow runs: one run for the suite, a child run per planner.

The suite's run (tags ``kind=suite``, ``suite``) holds every aggregate as
``suite/<planner>/<field>`` (the fields of
:data:`~components.evaluation.aggregate.AGGREGATE_FIELDS`), the params and the files
(``results.json``, ``rooms.csv``, ``suite.png``). Each planner's child run (tags
``kind=planner``, ``planner``, ``suite``) holds the same numbers as ``suite/<field>``, so
"which planner is best on the suite" is a sort of the runs table by, say,
``suite/distance_vs_zigzag_median``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from mlflow.entities import Metric

from components.evaluation.aggregate import aggregate_metrics
from components.tracking.mlflow_run import TrackedRun

PARENT_TAG = "mlflow.parentRunId"


def _log_children(run: TrackedRun, aggregates: Sequence[Mapping[str, object]], suite: str,
                  tags: Mapping[str, str]) -> None:
    experiment = run.client.get_run(run.run_id).info.experiment_id
    now = int(time.time() * 1000)
    for agg in aggregates:
        planner = str(agg["planner"])
        child = run.client.create_run(experiment, run_name=f"{planner}-suite-{suite}",
                                      tags={**tags, "kind": "planner", "planner": planner, PARENT_TAG: run.run_id})
        metrics = {k.split("/", 2)[2]: v for k, v in aggregate_metrics([agg]).items()}
        run.client.log_batch(child.info.run_id, metrics=[Metric(f"suite/{k}", v, now, 0) for k, v in metrics.items()])
        run.client.set_terminated(child.info.run_id, "FINISHED")


def log_suite(doc: Mapping[str, object], *, uri: str, experiment: str, run_name: str,
              params: Mapping[str, object] | None = None, files: Sequence[Path] = ()) -> str:
    """Log a suite ``results.json`` document (see :mod:`components.evaluation.suite_report`).

    Args:
        doc: the suite document (``suite``, ``episodes``, ``planners``, ``rooms``, ``aggregates``).
        uri: tracking URI.
        experiment: experiment name.
        run_name: the suite run's name.
        params: more params (seed, ...).
        files: artefacts of the suite run.

    Returns:
        The suite run's id.
    """
    suite = str(doc["suite"])
    tags = {"task": "evaluate", "suite": suite}
    run = TrackedRun(uri, experiment, run_name, tags={**tags, "kind": "suite"})
    try:
        run.log_params({"suite": suite, "episodes": doc["episodes"], "planners": doc["planners"],
                        "rooms": len(doc["rooms"]), **(params or {})})  # type: ignore[arg-type]
        run.log_summary(aggregate_metrics(doc["aggregates"]))  # type: ignore[arg-type]
        for path in files:
            run.log_artifact(path)
        _log_children(run, doc["aggregates"], suite, tags)  # type: ignore[arg-type]
    except BaseException:
        run.finish("FAILED")
        raise
    run.finish()
    return run.run_id
