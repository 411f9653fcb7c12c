"""Addresses inside the MLflow 3.18 UI: an experiment's runs table, a run's page, the compare view.

MLflow 3.18's UI decides between its GenAI view and its model-training view in the browser
alone: the address's ``workflowType`` parameter, else the browser's localStorage key
``mlflow.workflowType_v1``, else GenAI (``mlflow/server/js``: the ``workflowType`` context
provider; the experiment tag ``mlflow.experimentKind`` is not read while the sidebar's
switch is shown, which 3.18 always does). Nothing in the tracking store changes that, so
every link made here carries ``workflowType=machine_learning``.

The links are relative to the UI's root (``#/...``): they work in a run's description
(Markdown) and, prefixed with the server's address, in a browser.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from urllib.parse import quote, urlencode

#: The address parameter that opens the model-training view.
TRAINING_VIEW = "workflowType=machine_learning"


def runs_table_url(experiment_id: str, search_filter: str | None = None, order_by: str | None = None,
                   ascending: bool = True) -> str:
    """An experiment's runs table in the training view, optionally filtered and sorted.

    Args:
        experiment_id: the experiment's id.
        search_filter: an MLflow search filter, e.g. ``tags.kind = 'train'``.
        order_by: a column such as ``metrics.`summary/frames_to_solve```.
        ascending: sort order of ``order_by``.
    """
    query = {"workflowType": "machine_learning"}
    if search_filter:
        query["searchFilter"] = search_filter
    if order_by:
        query.update(orderByKey=order_by, orderByAsc=str(bool(ascending)).lower())
    return f"#/experiments/{experiment_id}/runs?{urlencode(query, quote_via=quote)}"


def run_page_url(experiment_id: str, run_id: str) -> str:
    """A run's page (its description, params, metrics and artefacts) in the training view."""
    return f"#/experiments/{experiment_id}/runs/{run_id}?{TRAINING_VIEW}"


def compare_url(run_ids: Sequence[str], experiment_ids: Sequence[str]) -> str:
    """MLflow's compare view of ``run_ids``: their params and metrics side by side."""
    runs, exps = json.dumps(list(run_ids)), json.dumps(sorted(set(experiment_ids)))
    return f"#/compare-runs?runs={quote(runs, safe='')}&experiments={quote(exps, safe='')}&{TRAINING_VIEW}"
