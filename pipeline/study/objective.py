"""Optuna's objective around a study's ``run_trial``: the trial's MLflow runs, its end state, its numbers.

A trial's crash is recorded (its runs end FAILED with the error) and the study goes on; a
user error (a bad override of the trial) stops the study; a pruned trial ends KILLED.
"""

from __future__ import annotations

import logging
from pathlib import Path

import optuna

from components.env.maps.errors import MapError
from components.tracking.schema import OBJECTIVE
from components.tracking.study_runs import StudyRuns
from pipeline.settings.errors import ConfigError
from pipeline.settings.study import StudySettings
from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult

log = logging.getLogger(__name__)
#: Errors that are the user's, not the trial's: they stop the study (one line, exit 2).
USER_ERRORS = (ConfigError, MapError, FileNotFoundError)


class TrialFailed(RuntimeError):
    """A trial raised (it diverged, or crashed): recorded as failed, and the study goes on."""


def make_objective(definition: StudyDefinition, s: StudySettings, runs: StudyRuns, parent: str, out_dir: Path):
    """Optuna's objective around ``definition.run_trial``: its runs, named and tagged, under the parent."""

    def objective(trial: optuna.Trial) -> float:
        cfg = s.config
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


