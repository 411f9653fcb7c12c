"""The ``tracking`` section turned into runs: training runs, their checkpoints, evaluation runs.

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

from mlflow.tracking import MlflowClient
from omegaconf import DictConfig, OmegaConf

from components.env.maps.grid_map import GridMap
from components.tracking.evaluation_runs import SOURCE_TAG, EvaluationRuns, evaluation_key, log_evaluation
from components.tracking.mlflow_run import TrackedRun, default_uri
from components.training.checkpoint import previous_path
from components.tracking.store import NAME_TAG, RUN_KEY_TAG, experiment_id, runs_with_tags, unique_run_name
from pipeline.errors import ConfigError
from pipeline.params import planner_params
from pipeline.store_checks import store_lock

CHECKPOINT_FILE = "last.pt"


def uri(cfg: DictConfig) -> str:
    return default_uri(cfg.tracking.get("uri"))


def artifacts(cfg: DictConfig) -> str | None:
    value = cfg.tracking.get("artifacts")
    return None if value in (None, "") else str(value)


def checkpoint_path(cfg: DictConfig, run_key: str, run_id: str) -> Path:
    """``<train.checkpoint_dir>/<run key>/<run id>/last.pt``."""
    return Path(str(cfg.train.checkpoint_dir)) / run_key / run_id / CHECKPOINT_FILE


def resume_run(cfg: DictConfig, run_key: str) -> tuple[str, Path]:
    """The newest run of ``run_key`` in this store and its checkpoint (``train.resume=true``).

    Raises:
        ConfigError: no such run, or its checkpoint is gone.
    """
    client = MlflowClient(tracking_uri=uri(cfg))
    exp = client.get_experiment_by_name(str(cfg.tracking.experiment))
    runs = [] if exp is None else runs_with_tags(client, exp.experiment_id, {RUN_KEY_TAG: run_key}, max_results=1)
    if not runs:
        raise ConfigError(f"train.resume: no earlier run {run_key!r} in {uri(cfg)!r} (experiment "
                          f"{cfg.tracking.experiment!r}); run without train.resume=true to start one")
    run_id = runs[0].info.run_id
    path = checkpoint_path(cfg, run_key, run_id)
    if not (path.is_file() or previous_path(path).is_file()):
        raise ConfigError(f"train.resume: run {runs[0].info.run_name!r} ({run_id}) has no checkpoint at "
                          f"{str(path)!r}; run without train.resume=true to start a new one")
    return run_id, path


def open_train_run(cfg: DictConfig, run_key: str, tags: Mapping[str, Any], run_id: str | None = None,
                   parent_run_id: str | None = None) -> TrackedRun:
    """Start (or, with ``run_id``, reattach to) the training run of ``run_key``.

    ``tracking.run_name`` names the run instead of its key (a study's trials: what varies),
    ``tracking.tags`` adds tags (a study's ``study``, ``trial``, ...).
    """
    store, shown = uri(cfg), str(cfg.tracking.get("run_name") or run_key)
    extra = extra_tags(cfg.tracking.get("tags"))
    name_tags = {RUN_KEY_TAG: run_key, **({NAME_TAG: shown} if shown != run_key else {})}
    name = shown
    with store_lock(store):  # the name is picked and taken at once: concurrent runs of a key get distinct names
        if run_id is None:
            client = MlflowClient(tracking_uri=store)
            exp = experiment_id(client, str(cfg.tracking.experiment), store, artifacts(cfg))
            name = unique_run_name(client, exp, shown, tag=NAME_TAG if shown != run_key else RUN_KEY_TAG)
        try:
            return TrackedRun(store, str(cfg.tracking.experiment), name, {**tags, **extra, **name_tags},
                              run_id=run_id, parent_run_id=parent_run_id, artifacts=artifacts(cfg),
                              system_metrics=bool(cfg.tracking.get("system_metrics", False)))
        except ValueError as err:
            raise ConfigError(str(err)) from err


def extra_tags(value: Any) -> dict[str, str]:
    """``tracking.tags`` as run tags; ConfigError unless it is a mapping."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"tracking.tags: expected a mapping such as {{team: robots}}, got {value!r}")
    return {str(k): str(v) for k, v in value.items()}


def map_fingerprint(gmap: GridMap) -> str:
    """A hash of what makes a room: obstacles, start, heading, diagonal rule."""
    h = hashlib.sha256(gmap.obstacles.tobytes())
    h.update(repr((gmap.obstacles.shape, tuple(gmap.start), gmap.heading, gmap.block_corner_cutting)).encode())
    return h.hexdigest()[:16]


def _planner_settings(cfg: DictConfig, name: str) -> Any:
    entry = cfg.planners.get(name) if cfg.get("planners") else None
    return None if entry is None else OmegaConf.to_container(entry, resolve=True)


def log_room(cfg: DictConfig, gmap: GridMap, doc: Mapping[str, Any], *, planners: Sequence[str], episodes: int,
             max_steps: int, params: Mapping[str, Any], folder: Path | None, files: Sequence[Path] = (),
             extra_metrics: Mapping[str, Mapping[str, float]] | None = None,
             parent_run_id: str | None = None, reuse: bool = True, kind: str = "evaluate") -> EvaluationRuns:
    """Log ``doc`` restricted to ``planners`` as a room run of ``tracking.eval_experiment``.

    ``reuse``: an identical evaluation already stored (same room, planner settings,
    episodes, cap, seed) is linked instead of logged again. A planner whose numbers
    depend on a checkpoint is never reused (``policy``). The room run is named
    ``<kind>-<map>-s<seed>`` (``evaluate``, or ``baselines`` for a training run's), its
    planner children ``<kind>-<planner>-<map>``; all carry the tags ``source`` (the kind)
    and ``episodes`` (how many episodes each number averages).
    """
    sub = dict(doc, planners=[p for p in doc["planners"] if p["planner"] in planners])
    key = None
    if reuse and "policy" not in planners:
        key = evaluation_key({"map": map_fingerprint(gmap), "label": doc["map"], "episodes": episodes,
                              "max_steps": max_steps, "seed": int(cfg.seed), "start": str(cfg.env.start),
                              "planners": {p: _planner_settings(cfg, p) for p in planners}})
    pictures = {}
    if folder is not None:
        pictures = {p: folder / f"path_{p}.png" for p in planners if (folder / f"path_{p}.png").is_file()}
    with store_lock(uri(cfg)):  # looked up and logged at once: concurrent runs log a shared baseline once
        return log_evaluation(uri(cfg), str(cfg.tracking.eval_experiment), sub,
                              name=f"{kind}-{Path(str(doc['map'])).stem}-s{cfg.seed}",
                              tags={"task": "evaluate", "seed": cfg.seed, SOURCE_TAG: kind, "episodes": int(episodes)},
                              params={**params, "eval.planners": list(planners)},
                              planner_params={p: planner_params(cfg, p) for p in planners}, key=key,
                              files=list(files), pictures=pictures, extra_metrics=extra_metrics,
                              parent_run_id=parent_run_id, artifacts=artifacts(cfg))
