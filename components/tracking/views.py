"""What the MLflow UI shows first: each experiment's description and its runs table's columns.

An experiment made here gets a description saying what it holds and how to read it
(MLflow shows it above the runs table; the experiment tag ``mlflow.note.content``) and a
tag naming its kind (``train``, ``evaluate``, ``study``). MLflow makes an empty experiment
"Default" in every new store; once the project makes one of its own, an empty Default is
deleted, so the experiments list holds only what this project wrote.

MLflow 3.18's runs table shows Dataset, Source and Models by default and takes no columns
from its address, but it opens a *shared view* saved on the experiment: the tag
``mlflow.sharedViewState.<key>`` holds the view (filter, sort, ``selectedColumns``) as JSON,
and ``?viewStateShareKey=<key>`` opens it (``mlflow/server/js``: ``useSharedExperimentViewState``).
:func:`default_view` saves one with the columns that answer: the objective, frames to solve,
the zero-shot numbers, the duration.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

from mlflow.tracking import MlflowClient

from components.tracking.links import TRAINING_VIEW
from components.tracking.tags import NOTE_TAG, ROLE_TAG

#: Experiment tag naming what an experiment holds.
EXPERIMENT_KIND_TAG = "cleaning_robot.experiment"
#: Experiment tag prefix of MLflow's shared views, and the address parameter that opens one.
SHARED_VIEW_PREFIX, SHARED_VIEW_PARAM = "mlflow.sharedViewState.", "viewStateShareKey"

DESCRIPTIONS = {
    "train": ("Training runs (`task=train`), one a run, named `<algo>-<variant>-<map>-s<seed>`. A run's page "
              "reads first: whether and when it solved its training rooms (`summary/solved`, "
              "`summary/frames_to_solve`: the first greedy check that cleaned every training room), then Table I "
              "on its zero-shot room (`zeroshot/*`: the trained policy there). Tick runs and press *Compare* to see "
              "them side by side; the *Chart* view overlays their learning curves on one frames axis."),
    "evaluate": ("Evaluation runs: one a room (tag `kind=room`; `task=evaluate`, or the baselines a training run "
                 "compares itself with) or a suite (`kind=suite`), each with a child run per planner "
                 "(`kind=planner`) holding `eval/*` (a room) or `suite/*` (a suite). A room or suite run's "
                 "description holds its table. Which planner cleans room X best: filter "
                 "`tags.map = 'X' and tags.kind = 'planner'` and sort by `eval/coverage`, then `eval/distance_m`."),
    "study": ("`study={study}`: the parent run `study-{study}` holds the answer on its page: what the study varies, "
              "ranked over the seeds with the range and a verdict (best, a tie, or no clear winner), then a row per "
              "trial. The trials' training runs nest under it, one a trial and seed, each with its "
              "`study/objective`."),
}
METRIC, PARAM, TAG, DURATION = "metrics.`{}`", "params.`{}`", "tags.`{}`", "attributes.`Duration`"
#: The runs table's columns, by experiment kind: the objective and the paper's quantities first.
COLUMNS: dict[str, tuple[str, ...]] = {
    "train": (TAG.format("variant"), METRIC.format("summary/solved"), METRIC.format("summary/frames_to_solve"),
              METRIC.format("zeroshot/coverage"), METRIC.format("zeroshot/distance_m"),
              METRIC.format("zeroshot/rotations"), METRIC.format("zeroshot/cleaning_time_s"), DURATION),
    "study": (METRIC.format("study/objective"), METRIC.format("summary/solved"),
              METRIC.format("summary/frames_to_solve"), METRIC.format("zeroshot/coverage"),
              METRIC.format("zeroshot/distance_m"), DURATION),
    "evaluate": (TAG.format("map"), TAG.format("planner"), METRIC.format("eval/coverage"),
                 METRIC.format("eval/distance_m"), METRIC.format("eval/rotations"),
                 METRIC.format("eval/cleaning_time_s"), DURATION),
}


def describe(client: MlflowClient, experiment_id: str, kind: str, tags: Mapping[str, str], study: str = "") -> None:
    """Give an experiment its kind and description, where it has none (``tags``: its present tags;
    ``study``: the study's name, for a study's experiment)."""
    if kind not in DESCRIPTIONS:
        raise ValueError(f"kind: expected one of {sorted(DESCRIPTIONS)}, got {kind!r}")
    if EXPERIMENT_KIND_TAG not in tags:
        client.set_experiment_tag(experiment_id, EXPERIMENT_KIND_TAG, kind)
    if not tags.get(NOTE_TAG):
        client.set_experiment_tag(experiment_id, NOTE_TAG, DESCRIPTIONS[kind].format(study=study))


def hide_empty_default(client: MlflowClient) -> None:
    """Delete MLflow's "Default" experiment when it holds no run (it is restored by ``mlflow experiments restore``)."""
    default = client.get_experiment_by_name("Default")
    if default is None or default.lifecycle_stage != "active":
        return
    if not client.search_runs([default.experiment_id], max_results=1, run_view_type=3):  # 3: active and deleted
        client.delete_experiment(default.experiment_id)


def experiment_kind(client: MlflowClient, experiment_id: str, tags: Mapping[str, str], name: str) -> str:
    """An experiment's kind: its tag, else read from what it holds (stores written before the tag)."""
    if tags.get(EXPERIMENT_KIND_TAG) in COLUMNS:
        return tags[EXPERIMENT_KIND_TAG]
    if client.search_runs([experiment_id], f"tags.{ROLE_TAG} = 'parent'", max_results=1):
        return "study"
    return "evaluate" if name.endswith("-evaluate") else "train"


def default_view(client: MlflowClient, experiment_id: str, kind: str, search_filter: str | None = None,
                 order_by: str | None = None, ascending: bool = True, columns: Sequence[str] = ()) -> str:
    """Save the experiment's default runs-table view (:data:`COLUMNS` of ``kind`` and ``columns``) and
    return its address, relative to the UI's root."""
    state: dict[str, object] = {"selectedColumns": [*COLUMNS[kind], *columns]}
    if search_filter:
        state["searchFilter"] = search_filter
    if order_by:
        state.update(orderByKey=order_by, orderByAsc=bool(ascending))
    key = f"cleaning-robot-{kind}"
    client.set_experiment_tag(experiment_id, SHARED_VIEW_PREFIX + key, json.dumps(state))
    return f"#/experiments/{experiment_id}/runs?{SHARED_VIEW_PARAM}={key}&{TRAINING_VIEW}"
