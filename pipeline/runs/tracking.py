"""The ``tracking`` settings turned into runs: training runs and evaluation runs.

- A training run is named ``<algo>-<variant>-<map>-s<seed>[suffix]`` (the run key), with
  ``-r2``, ``-r3``, ... for later runs of the same key, so no two runs share a name.
- Its checkpoint is ``<train.checkpoint_dir>/<run key>/<run id>/last.pt``: unique per run;
  ``train.resume=true`` continues the newest run of the key in this store.
- Evaluations (``task=evaluate``, a training run's baselines) go to
  ``tracking.eval_experiment`` as a room run with a child per planner
  (:mod:`components.tracking.evaluation_runs`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from mlflow.exceptions import MlflowException
from mlflow.tracking import MlflowClient

from components.env.maps.grid_map import GridMap
from components.evaluation.reports.table_i import table_markdown
from components.tracking.evaluation_runs import SOURCE_TAG, EvaluationRuns, evaluation_key, log_evaluation
from components.tracking.mlflow_run import TrackedRun
from components.tracking.store import NAME_TAG, RUN_KEY_TAG, experiment_id, store_error, unique_run_name
from components.tracking.store_guard import store_lock
from pipeline.settings.errors import ConfigError
from pipeline.settings.load import Settings
from pipeline.settings.params import planner_params


def open_train_run(settings: Settings, tags: Mapping[str, Any], run_id: str | None = None,
                   parent_run_id: str | None = None) -> TrackedRun:
    """Start (or, with ``run_id``, reattach to) the training run of the settings' run key.

    ``tracking.run_name`` names the run instead of its key (a study's trials: what varies),
    ``tracking.tags`` adds tags (a study's ``study``, ``trial``, ...). A store that cannot be
    opened is a ConfigError in one line.
    """
    try:
        return _open_train_run(settings, tags, run_id, parent_run_id)
    except MlflowException as err:
        raise ConfigError(str(store_error(settings.tracking.uri, err))) from err


def _open_train_run(settings: Settings, tags: Mapping[str, Any], run_id: str | None,
                    parent_run_id: str | None) -> TrackedRun:
    t, run_key = settings.tracking, settings.run_key
    shown = t.run_name or run_key
    name_tags = {RUN_KEY_TAG: run_key, **({NAME_TAG: shown} if shown != run_key else {})}
    name = shown
    with store_lock(t.uri):  # the name is picked and taken at once: concurrent runs of a key get distinct names
        if run_id is None:
            client = MlflowClient(tracking_uri=t.uri)
            exp = experiment_id(client, t.experiment, t.uri, t.artifacts, kind="train")
            name = unique_run_name(client, exp, shown, tag=NAME_TAG if shown != run_key else RUN_KEY_TAG)
        try:
            return TrackedRun(t.uri, t.experiment, name, {**tags, **t.tags, **name_tags}, run_id=run_id,
                              parent_run_id=parent_run_id, artifacts=t.artifacts, system_metrics=t.system_metrics)
        except ValueError as err:
            raise ConfigError(str(err)) from err


def map_fingerprint(gmap: GridMap) -> str:
    """A hash of what makes a room: obstacles, start, heading, diagonal rule."""
    h = hashlib.sha256(gmap.obstacles.tobytes())
    h.update(repr((gmap.obstacles.shape, tuple(gmap.start), gmap.heading, gmap.block_corner_cutting)).encode())
    return h.hexdigest()[:16]


def log_room(settings: Settings, gmap: GridMap, doc: Mapping[str, Any], *, planners: Sequence[str],
             episodes: int, max_steps: int, params: Mapping[str, Any], folder: Path | None,
             files: Sequence[Path] = (), extra_metrics: Mapping[str, Mapping[str, float]] | None = None,
             parent_run_id: str | None = None, reuse: bool = True, kind: str = "evaluate",
             start_time: int | None = None, description: str | None = None) -> EvaluationRuns:
    """Log ``doc`` restricted to ``planners`` as a room run of ``tracking.eval_experiment``.

    ``reuse``: an identical evaluation already stored (same room, planner settings,
    episodes, cap, seed) is linked instead of logged again. A planner whose numbers
    depend on a checkpoint is never reused (``policy``). The room run is named
    ``<kind>-<map>-s<seed>`` (``evaluate``, or ``baselines`` for a training run's), its
    planner children ``<kind>-<planner>-<map>``; all carry the tags ``source`` (the kind)
    and ``episodes`` (how many episodes each number averages). The room run's description
    is its table (Table I's columns, rounded; ``description`` replaces it), its duration the
    evaluation's when ``start_time`` (ms since the epoch) says when it began.
    """
    t, seed, registry = settings.tracking, settings.seed, settings.planners
    sub = dict(doc, planners=[p for p in doc["planners"] if p["planner"] in planners])
    key = None
    if reuse and "policy" not in planners:
        start = settings.env.start if settings.env.start_tile is None else list(settings.env.start_tile)
        key = evaluation_key({"map": map_fingerprint(gmap), "label": doc["map"], "episodes": episodes,
                              "max_steps": max_steps, "seed": seed, "start": str(start),
                              "planners": {p: registry.settings(p) for p in planners}})
    pictures = {}
    if folder is not None:
        pictures = {p: folder / f"path_{p}.png" for p in planners if (folder / f"path_{p}.png").is_file()}
    with store_lock(t.uri):  # looked up and logged at once: concurrent runs log a shared baseline once
        return log_evaluation(t.uri, t.eval_experiment, sub, name=f"{kind}-{Path(str(doc['map'])).stem}-s{seed}",
                              tags={"task": "evaluate", "seed": seed, SOURCE_TAG: kind, "episodes": int(episodes)},
                              params={**params, "eval.planners": list(planners)},
                              planner_params={p: planner_params(registry, p) for p in planners}, key=key,
                              files=list(files), pictures=pictures, extra_metrics=extra_metrics,
                              parent_run_id=parent_run_id, artifacts=t.artifacts, start_time=start_time,
                              description=table_markdown(sub, level=3) if description is None else description)
