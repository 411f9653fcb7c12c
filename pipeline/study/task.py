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
import logging
import time
from typing import Any

import optuna

from components.tracking.study_runs import StudyRuns
from pipeline.runs.outputs import output_dir
from pipeline.settings.load import Settings
from pipeline.settings.study import StudySettings
from pipeline.study.grid import planned_trials, sampler_seed
from pipeline.study.objective import TrialFailed, make_objective
from pipeline.study.stale import watch_stale_trials
from pipeline.study.storage import open_storage, open_study
from pipeline.study.summary import summarize

log = logging.getLogger(__name__)
#: Study user attribute: tracking URI -> the parent run's id there.
PARENT_ATTR = "mlflow_parent_runs"


def study_task(settings: Settings) -> dict[str, Any]:
    """Run ``study.n_trials`` more trials of ``study=<name>`` (or the grid's rest); summarise."""
    s = settings.study
    if s is None:
        raise ValueError("study_task: expected settings of a study (study=<name>), got study=none")
    definition, cfg = s.definition, s.config
    storage = open_storage(s)
    study, created = open_study(storage, s.name, definition.direction)
    study.sampler = definition.sampler(cfg, sampler_seed(settings.seed, s, study))
    study.pruner = definition.pruner(cfg)
    if created:
        for params in definition.initial_trials(cfg):
            study.enqueue_trial(params)
    runs = StudyRuns(settings.tracking.uri, s.experiment, settings.tracking.artifacts)
    parent = parent_run(study, runs, created, s)
    watch_stale_trials(storage, runs, parent, s.name)
    out_dir = output_dir()
    n, callbacks = planned_trials(study, definition, s)
    if s.max_trials is not None:
        states = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
        callbacks.append(optuna.study.MaxTrialsCallback(s.max_trials, states=states))
    log.info("study %s: %d trials to run (%d stored) on %s", s.name, n, len(study.trials), s.storage)
    try:
        if n:
            study.optimize(make_objective(definition, s, runs, parent, out_dir), n_trials=n,
                           catch=(TrialFailed,), callbacks=callbacks, gc_after_trial=True)
    except BaseException:
        runs.finish(parent, "KILLED")
        raise
    doc = summarize(study, definition, s, runs, parent, out_dir)
    runs.finish(parent)
    (out_dir / "study.json").write_text(json.dumps(doc, indent=2, default=str))
    best = f"best {doc['best_params']} (objective {doc['best_value']:.4g})" if doc["best_params"] else "no trial scored"
    if len(doc.get("tied", [])) > 1:
        best = f"a tie: trials {doc['tied']} share the best objective {doc['best_value']:.4g}"
    print(f"study {s.name}: {doc['complete']} complete, {doc['pruned']} pruned, {doc['failed']} failed, "
          f"{doc['running']} running, {doc['waiting']} waiting of {doc['trials']} trials; {best}; "
          f"figures in {out_dir}")
    return doc


def parent_run(study: optuna.Study, runs: StudyRuns, created: bool, s: StudySettings) -> str:
    """The study's parent run at this tracking URI: stored with the study, made once."""
    for _ in range(1 if created else 120):  # a worker that did not create the study waits for its creator
        known = study.user_attrs.get(PARENT_ATTR, {}).get(runs.uri)
        if known and runs.exists(known):
            runs.reopen(known)
            return known
        if created or known is not None:
            break
        time.sleep(0.25)
    run_id = runs.start_parent(s.name, {"study": dict(s.section), "storage_kind": s.storage.split(":")[0]})
    study.set_user_attr(PARENT_ATTR, {**study.user_attrs.get(PARENT_ATTR, {}), runs.uri: run_id})
    return run_id
