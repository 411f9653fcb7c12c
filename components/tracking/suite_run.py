"""A suite evaluation as MLflow runs: one run for the suite, a child run per planner.

The suite's run (tags ``kind=suite``, ``suite``, ``run_key``; named
``evaluate-suite-<name>-s<seed>``, later ones ``-r2``, ...; its description the aggregate
table, rounded; its duration the evaluation's) holds every aggregate as
``suite/<planner>/<field>`` (the fields of
:data:`~components.evaluation.reports.aggregate.AGGREGATE_FIELDS`), the params and the files
(``results.json``, ``rooms.csv``, ``suite.png``). Each planner's child run (tags
``kind=planner``, ``planner``, ``suite``) holds the same numbers as ``suite/<field>``, so
"which planner is best on the suite" is a sort of the runs table by, say,
``suite/distance_vs_zigzag_median``. Runs are written through the client
(:func:`~components.tracking.evaluation_runs.log_run`): no active run is touched.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from mlflow.tracking import MlflowClient

from components.evaluation.reports.aggregate import aggregate_metrics
from components.tracking.evaluation_runs import KIND_TAG, SOURCE_TAG, log_run
from components.tracking.store import RUN_KEY_TAG, experiment_id, unique_run_name


def log_suite(doc: Mapping[str, object], *, uri: str, experiment: str, run_name: str,
              params: Mapping[str, object] | None = None, files: Sequence[Path] = (),
              artifacts: str | None = None, start_time: int | None = None, description: str | None = None) -> str:
    """Log a suite ``results.json`` document (see :mod:`components.evaluation.reports.suite_report`).

    Args:
        doc: the suite document (``suite``, ``episodes``, ``planners``, ``rooms``, ``aggregates``).
        uri: tracking URI.
        experiment: experiment name (created when missing).
        run_name: the suite run's name (made unique with ``-r2``, ...).
        params: more params (seed, ...).
        files: artefacts of the suite run.
        artifacts: artefact root of a new experiment (``None``: beside a local store).
        start_time: when the evaluation began (ms since the epoch): the suite run's duration is then true.
        description: the suite run's description (Markdown: the aggregate table).

    Returns:
        The suite run's id.
    """
    client = MlflowClient(tracking_uri=uri)
    exp = experiment_id(client, experiment, uri, artifacts, kind="evaluate")
    suite = str(doc["suite"])
    tags = {"task": "evaluate", "suite": suite, SOURCE_TAG: "evaluate", "episodes": str(doc["episodes"])}
    aggregates: Sequence[Mapping[str, object]] = doc["aggregates"]  # type: ignore[assignment]
    run_params = {"suite": suite, "episodes": doc["episodes"], "planners": doc["planners"],
                  "rooms": len(doc["rooms"]), **(params or {})}  # type: ignore[arg-type]
    parent = log_run(client, exp, unique_run_name(client, exp, run_name),
                     {**tags, KIND_TAG: "suite", RUN_KEY_TAG: run_name}, run_params, aggregate_metrics(aggregates),
                     [(Path(f), None) for f in files], finish=False, start_time=start_time, description=description)
    try:
        for agg in aggregates:
            planner = str(agg["planner"])
            own = {f"suite/{k.split('/', 2)[2]}": v for k, v in aggregate_metrics([agg]).items()}
            log_run(client, exp, f"{planner}-suite-{suite}", {**tags, KIND_TAG: "planner", "planner": planner},
                    {"planner": planner, "suite": suite}, own, [], parent=parent)
    except BaseException:
        client.set_terminated(parent, "FAILED")
        raise
    client.set_terminated(parent, "FINISHED")
    return parent
