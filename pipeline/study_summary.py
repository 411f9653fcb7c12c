"""What a study leaves at the end of each command: its figures, Optuna's plots, a table, the best.

Everything is written to the run folder and logged to the study's parent MLflow run
(``optuna/`` for Optuna's plots, ``figures/`` for the study's own, ``trials.csv`` and
``study.json`` at the top), so the MLflow UI shows a whole study in one place.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from components.tracking.study_runs import StudyRuns  # noqa: E402
from studies.base import StudyDefinition, completed  # noqa: E402

log = logging.getLogger(__name__)
#: Optuna's matplotlib plots written for every study with finished trials.
PLOTS = {"history": "plot_optimization_history", "importance": "plot_param_importances", "slice": "plot_slice"}


def optuna_plots(study: optuna.Study, out_dir: Path) -> list[Path]:
    """Optimisation history, parameter importance and slice plots (those the trials allow)."""
    from optuna.visualization import matplotlib as ovm

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, func in PLOTS.items():
        if name == "importance" and len(completed(study)) < 2:
            continue
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # Optuna marks its matplotlib plots experimental
                axes = getattr(ovm, func)(study)
        except (ValueError, RuntimeError, ZeroDivisionError, IndexError) as err:
            log.info("no %s plot: %s", name, err)
            continue
        first = axes.flat[0] if hasattr(axes, "flat") else axes
        path = out_dir / f"{name}.png"
        first.figure.savefig(path, dpi=100, bbox_inches="tight")
        plt.close(first.figure)
        paths.append(path)
    return paths


def counts(study: optuna.Study) -> dict[str, int]:
    states = [t.state for t in study.get_trials(deepcopy=False)]
    S = optuna.trial.TrialState
    return {"trials": len(states), "complete": states.count(S.COMPLETE), "pruned": states.count(S.PRUNED),
            "failed": states.count(S.FAIL), "running": states.count(S.RUNNING), "waiting": states.count(S.WAITING)}


def summarize(study: optuna.Study, definition: StudyDefinition, cfg: DictConfig, runs: StudyRuns, parent: str,
              out_dir: Path) -> dict[str, Any]:
    """Figures, plots, table and the best trial; logged to the parent run; the summary document."""
    out_dir.mkdir(parents=True, exist_ok=True)
    doc: dict[str, Any] = {"study": str(cfg.study.name), "storage": str(cfg.study.storage),
                           "parent_run_id": parent, **counts(study), "best_params": {}, "best_value": float("nan")}
    if completed(study):
        best = study.best_trial
        doc.update(best_params=best.params, best_value=best.value, best_trial=best.number,
                   best_run_id=best.user_attrs.get("run_id"))
        runs.set_tags(parent, {f"best.{k}": v for k, v in best.params.items()} | {"best.trial": best.number})
        runs.log_metrics(parent, {"best_value": best.value})
    runs.log_metrics(parent, {f"trials_{k}": v for k, v in counts(study).items()})
    table = out_dir / "trials.csv"
    study.trials_dataframe(attrs=("number", "value", "params", "state", "duration")).to_csv(table, index=False)
    runs.log_artifact(parent, table)
    if bool(cfg.study.figures):
        for path in optuna_plots(study, out_dir / "optuna"):
            runs.log_artifact(parent, path, "optuna")
        for path in definition.summarize(study, cfg, out_dir):
            runs.log_artifact(parent, path, "figures")
    runs.log_json(parent, doc, "study.json")
    return doc
