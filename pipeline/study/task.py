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
settings, its description (the answer: :mod:`pipeline.study.ranking`; the results table, a
link to the compare view), the answer's numbers as metrics, Optuna's plots, the study's
figures and table.

A study keeps its recipe (the settings its trials share: budget, maps, the seeds' training);
a later command with another recipe is refused in one line naming the differences and the
``study.name`` that starts a new study, so no ranking mixes trials of two recipes.
"""

from __future__ import annotations

import json
import logging
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import optuna

from components.tracking.study_runs import StudyRuns
from pipeline.runs.outputs import output_dir
from pipeline.settings.load import Settings
from pipeline.settings.study import StudySettings, changed_study, recipe_changes
from pipeline.study.definition import objective_of, pruned_at
from pipeline.study.grid import planned_trials, sampler_seed
from pipeline.study.objective import TrialFailed, make_objective
from pipeline.study.stale import watch_stale_trials
from pipeline.study.storage import open_storage, open_study
from pipeline.study.summary import summarize

log = logging.getLogger(__name__)
#: Study user attribute: tracking URI -> the parent run's id there.
PARENT_ATTR = "mlflow_parent_runs"
#: Study user attribute: the recipe its trials share (:func:`pipeline.settings.study.study_recipe`).
RECIPE_ATTR = "recipe"


def study_task(settings: Settings) -> dict[str, Any]:
    """Run ``study.n_trials`` more trials of ``study=<name>`` (or the grid's rest); summarise."""
    s = settings.study
    if s is None:
        raise ValueError("study_task: expected settings of a study (study=<name>), got study=none")
    definition, cfg = s.definition, s.config
    storage = open_storage(s)
    study, created = open_study(storage, s.name, definition.direction)
    check_recipe(study, created, s, storage)
    study.sampler = definition.sampler(cfg, sampler_seed(settings.seed, s, study))
    study.pruner = definition.pruner(cfg)
    if created:
        for params in definition.initial_trials(cfg):
            study.enqueue_trial(params)
    runs = StudyRuns(settings.tracking.uri, s.experiment, settings.tracking.artifacts, study=s.name)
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
            with quiet_optuna():  # its "Best is trial N" line names one seed's trial, not the study's answer
                study.optimize(make_objective(definition, s, runs, parent, out_dir), n_trials=n,
                               catch=(TrialFailed,), callbacks=[*callbacks, log_trial], gc_after_trial=True)
    except BaseException:
        runs.finish(parent, "KILLED")
        raise
    doc = summarize(study, definition, s, runs, parent, out_dir)
    runs.finish(parent)
    (out_dir / "study.json").write_text(json.dumps(doc, indent=2, default=str))
    print(summary_text(doc, s.name, out_dir))
    return doc


def check_recipe(study: optuna.Study, created: bool, s: StudySettings, storage: optuna.storages.BaseStorage) -> None:
    """Keep the new study's recipe; refuse a command whose recipe differs from the stored one's."""
    stored = study.user_attrs.get(RECIPE_ATTR)
    if created or stored is None:  # a study stored before recipes were kept takes this command's
        study.set_user_attr(RECIPE_ATTR, dict(s.recipe))
        return
    changes = recipe_changes(stored, s.recipe)
    if changes:
        raise changed_study(s.name, s.storage, changes, set(optuna.get_all_study_names(storage)))


@contextmanager
def quiet_optuna():
    """Optuna's own INFO lines off for a while (:func:`log_trial` says what a trial gave)."""
    level = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        yield
    finally:
        optuna.logging.set_verbosity(level)


def log_trial(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
    """One line a finished trial: its name, state and objective (the answer comes per variant, at the end)."""
    objective = objective_of(trial)
    said = pruned_at(trial) or trial.state.name.lower() + ("" if objective is None else f", objective {objective:.4f}")
    log.info("trial %d (%s) %s", trial.number, trial.user_attrs.get("label", "?"), said)


def summary_text(doc: dict[str, Any], name: str, out_dir: Path) -> str:
    """What the command prints at the end: each ranking a line an entry (the Optuna study's ``ranking``
    attribute holds the first one's lines), its verdict, then the counts and Optuna's best."""
    lines = []
    for r in doc.get("rankings", []):
        lines += [f"study {name}: {r['title']}", *(f"  {line}" for line in r["lines"]), r["sentence"]]
        lines += [f"not ranked: {a['name']} ({a['why']})" for a in r["apart"]]
    optuna_best = doc.get("optuna_best")
    best = (f"Optuna's best trial (one trial, not the answer above): {optuna_best}" if optuna_best
            else "no trial scored")
    lines.append(f"study {name}: {doc['complete']} complete, {doc['pruned']} pruned, {doc['failed']} failed, "
                 f"{doc['running']} running, {doc['waiting']} waiting of {doc['trials']} trials; {best}; "
                 f"figures in {out_dir}")
    return "\n".join(lines)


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
