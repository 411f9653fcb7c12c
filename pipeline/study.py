"""``study=<name>``: run a study of ``studies/`` on an Optuna storage, tracked in MLflow.

The storage (``study.storage``) holds the study: a SQLite file by default, so the same
command continues it (finished trials are kept, none is run twice); a PostgreSQL URL lets
many workers, on one machine or many, share one study. Workers beat a heartbeat; a trial
whose worker died is marked failed by the next worker that looks, and retried with the
same parameters (``study.max_retry``).

MLflow (``tracking.uri``, experiment ``study.experiment``): one parent run per study and,
nested under it, each trial's training runs (one a seed, named by what varies:
``ablation-no_es-s0``), or one run of its own for a trial that trains nothing. Each holds
the trial's ``study/objective`` beside its training metrics. The parent holds the study's
settings, its description (the results table, the ranking, a link to the compare view),
the best parameters (tags ``best.<param>``), Optuna's plots, the study's figures and table.
"""

from __future__ import annotations

import json
import itertools
import logging
import os
import time
from pathlib import Path
from typing import Any

import optuna
from hydra.errors import InstantiationException
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from components.env.maps.errors import MapError
from components.tracking.mlflow_run import default_uri
from components.tracking.schema import OBJECTIVE
from components.tracking.study_runs import StudyRuns
from pipeline.errors import ConfigError
from pipeline.outputs import output_dir
from pipeline.tracking import artifacts
from pipeline.study_stale import watch_stale_trials
from pipeline.study_storage import open_storage, open_study
from pipeline.study_summary import summarize
from studies.base import StudyDefinition, TrialContext, TrialResult

log = logging.getLogger(__name__)
#: Study user attribute: tracking URI -> the parent run's id there.
PARENT_ATTR = "mlflow_parent_runs"
#: Errors that are the user's, not the trial's: they stop the study (one line, exit 2).
USER_ERRORS = (ConfigError, MapError, FileNotFoundError)


class TrialFailed(RuntimeError):
    """A trial raised (it diverged, or crashed): recorded as failed, and the study goes on."""


def load_definition(cfg: DictConfig) -> StudyDefinition:
    try:
        definition = instantiate(cfg.study.definition)
    except InstantiationException as err:
        raise ConfigError(f"study={cfg.study.name}: {err.__cause__ or err}") from err
    if not isinstance(definition, StudyDefinition):
        raise ConfigError(f"study.definition: expected a studies.base.StudyDefinition, got {type(definition).__name__}")
    definition.check(cfg)
    return definition


def parent_run(study: optuna.Study, runs: StudyRuns, created: bool, cfg: DictConfig) -> str:
    """The study's parent run at this tracking URI: stored with the study, made once."""
    for _ in range(1 if created else 120):  # a worker that did not create the study waits for its creator
        known = study.user_attrs.get(PARENT_ATTR, {}).get(runs.uri)
        if known and runs.exists(known):
            runs.reopen(known)
            return known
        if created or known is not None:
            break
        time.sleep(0.25)
    settings = OmegaConf.to_container(cfg.study, resolve=True)
    run_id = runs.start_parent(str(cfg.study.name), {"study": settings, "storage_kind": str(cfg.study.storage).split(":")[0]})
    study.set_user_attr(PARENT_ATTR, {**study.user_attrs.get(PARENT_ATTR, {}), runs.uri: run_id})
    return run_id


def sampler_seed(cfg: DictConfig, study: optuna.Study) -> int:
    """``seed``, moved on by the trials already stored (a continued study draws new points, not its
    first ones again) and, on a shared server, by the process (workers starting together differ)."""
    seed = int(cfg.seed) + 7919 * len(study.trials)
    return seed if str(cfg.study.storage).startswith("sqlite") else seed + 104729 * os.getpid()


def _key(params: dict[str, Any], names: list[str]) -> tuple:
    return tuple((k, params.get(k)) for k in names)


def queue_grid(study: optuna.Study, grid: dict[str, list[Any]], n: int | None) -> int:
    """Enqueue the grid points no trial holds yet (at most ``n``); the trials now waiting.

    A point counts as held by a complete, pruned, running or waiting trial: a failed point
    is queued again on the next run, a finished one never.
    """
    names = list(grid)
    held = set()
    for t in study.get_trials(deepcopy=False):
        S = optuna.trial.TrialState
        if t.state in (S.COMPLETE, S.PRUNED, S.RUNNING):
            held.add(_key(t.params, names))
        elif t.state == S.WAITING:
            held.add(_key(t.system_attrs.get("fixed_params", {}), names))
    points = [dict(zip(names, values)) for values in itertools.product(*grid.values())]
    left = [p for p in points if _key(p, names) not in held]
    for params in left[:n] if n is not None else left:
        study.enqueue_trial(params)
    return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)))


def stop_when_queue_empty(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
    """A grid study ends when no queued point is left (other workers may have taken them)."""
    if not study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)):
        study.stop()


def check_n_trials(definition: StudyDefinition, cfg: DictConfig) -> None:
    """``study.n_trials`` is a positive integer (or null for a grid): checked before the storage or a run exists."""
    n = cfg.study.n_trials
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ConfigError(f"study.n_trials: expected a positive integer or null (a grid: all of it), got {n!r}")
    if n is None and definition.grid(cfg) is None:
        raise ConfigError(f"study.n_trials: study={cfg.study.name} searches, so it needs a number, got null")


def planned_trials(study: optuna.Study, definition: StudyDefinition, cfg: DictConfig) -> tuple[int, list]:
    """Trials this command runs (``study.n_trials``; a grid: its points not yet held) and callbacks."""
    check_n_trials(definition, cfg)
    n = cfg.study.n_trials
    grid = definition.grid(cfg)
    if grid is None:
        return n, []
    waiting = queue_grid(study, grid, n)
    return waiting, [stop_when_queue_empty]


def make_objective(definition: StudyDefinition, cfg: DictConfig, runs: StudyRuns, parent: str, out_dir: Path):
    """Optuna's objective around ``definition.run_trial``: its runs, named and tagged, under the parent."""

    def objective(trial: optuna.Trial) -> float:
        params = definition.suggest(trial, cfg)
        label = definition.trial_label(params, cfg)
        trial.set_user_attr("label", label)
        ctx = TrialContext(trial, cfg, params, parent, out_dir / f"trial-{trial.number:04d}", label)
        ctx.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            result = definition.run_trial(ctx)
        except optuna.TrialPruned:
            runs.end_trial_runs(parent, trial.number, "KILLED", {"state": "PRUNED"})
            raise
        except USER_ERRORS:
            runs.end_trial_runs(parent, trial.number, "FAILED", {"state": "FAIL"})
            raise
        except Exception as err:  # noqa: BLE001 - a trial's crash is recorded; the study goes on
            message = f"{type(err).__name__}: {err}"[:1000]
            log.warning("trial %d (%s) failed: %s", trial.number, label, message)
            trial.set_user_attr("error", message)
            if not runs.end_trial_runs(parent, trial.number, "FAILED", {"state": "FAIL", "error": message}):
                runs.finish(runs.start_trial_run(parent, ctx.run_tags(), params), "FAILED")
            raise TrialFailed(message) from err
        except BaseException:
            runs.end_trial_runs(parent, trial.number, "KILLED", {"state": "KILLED"})
            raise
        record_trial(trial, result, runs, parent, ctx)
        return result.value

    return objective


def record_trial(trial: optuna.Trial, result: TrialResult, runs: StudyRuns, parent: str, ctx: TrialContext) -> None:
    """The finished trial's numbers on each of its runs (a run of its own if it trained none) and in Optuna."""
    run_ids = [r.info.run_id for r in runs.trial_runs(parent, trial.number)]
    own = None
    if not run_ids:
        own = runs.start_trial_run(parent, ctx.run_tags(), ctx.params)
        run_ids = [own]
    metrics = {OBJECTIVE: result.value, **result.metrics}
    for run_id in run_ids:
        runs.log_metrics(run_id, metrics)
        runs.set_tags(run_id, {"state": "COMPLETE", **result.tags})
    for path in result.artefacts:
        runs.log_artifact(run_ids[0], path)
    if own is not None:
        runs.finish(own)
    for key, value in result.attrs.items():
        trial.set_user_attr(key, value)
    trial.set_user_attr("run_id", run_ids[0])
    trial.set_user_attr("run_ids", run_ids)
    trial.set_user_attr("row", {**result.row, "objective": result.value})


def study_task(cfg: DictConfig) -> dict[str, Any]:
    """Run ``study.n_trials`` more trials of ``study=<name>`` (or the grid's rest); summarise."""
    s = cfg.study
    definition = load_definition(cfg)
    check_n_trials(definition, cfg)  # before the storage: a bad count leaves no empty study, no parent run
    storage = open_storage(s)
    study, created = open_study(storage, str(s.name), definition.direction)
    study.sampler = definition.sampler(cfg, sampler_seed(cfg, study))
    study.pruner = definition.pruner(cfg)
    if created:
        for params in definition.initial_trials(cfg):
            study.enqueue_trial(params)
    runs = StudyRuns(default_uri(cfg.tracking.uri), str(s.experiment), artifacts(cfg))
    parent = parent_run(study, runs, created, cfg)
    watch_stale_trials(storage, runs, parent, str(s.name))
    out_dir = output_dir()
    n, callbacks = planned_trials(study, definition, cfg)
    if s.max_trials is not None:
        states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
        callbacks.append(optuna.study.MaxTrialsCallback(int(s.max_trials), states=states))
    log.info("study %s: %d trials to run (%d stored) on %s", s.name, n, len(study.trials), s.storage)
    try:
        if n:
            study.optimize(make_objective(definition, cfg, runs, parent, out_dir), n_trials=n,
                           catch=(TrialFailed,), callbacks=callbacks, gc_after_trial=True)
    except BaseException:
        runs.finish(parent, "KILLED")
        raise
    doc = summarize(study, definition, cfg, runs, parent, out_dir)
    runs.finish(parent)
    (out_dir / "study.json").write_text(json.dumps(doc, indent=2, default=str))
    best = f"best {doc['best_params']} (objective {doc['best_value']:.4g})" if doc["best_params"] else "no trial scored"
    if len(doc.get("tied", [])) > 1:
        best = f"a tie: trials {doc['tied']} share the best objective {doc['best_value']:.4g}"
    print(f"study {s.name}: {doc['complete']} complete, {doc['pruned']} pruned, {doc['failed']} failed, "
          f"{doc['running']} running, {doc['waiting']} waiting of {doc['trials']} trials; {best}; "
          f"figures in {out_dir}")
    return doc
