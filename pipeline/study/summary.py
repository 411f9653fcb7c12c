"""What a study leaves at the end of each command: its answer, figures, Optuna's plots, a table.

Everything is written to the run folder and logged to the study's parent MLflow run
(``optuna/`` for Optuna's plots, ``figures/`` for the study's own, ``trials.csv`` and
``study.json`` at the top), and the parent's description holds the results table
(:mod:`pipeline.study.note`), so the MLflow UI answers a study on one page.
"""

from __future__ import annotations

import json
import logging
import warnings
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402

from components.tracking.links import compare_url  # noqa: E402
from components.tracking.study_runs import COMPARE_TAG, NOTE_TAG, ROLE_TAG, StudyRuns  # noqa: E402
from components.tracking.tags import COLUMNS_TAG  # noqa: E402
from pipeline.settings.study import StudySettings  # noqa: E402
from pipeline.study.definition import StudyDefinition, best_trials, completed  # noqa: E402
from pipeline.study.note import study_note  # noqa: E402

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


def optuna_best(study: optuna.Study) -> str | None:
    """Optuna's best trial in words (several: a tie), or None when no trial scored."""
    best = best_trials(study)
    if not best:
        return None
    names = ", ".join(f"trial {t.number} {t.user_attrs.get('label', '')}".rstrip() for t in best[:3])
    more = f" and {len(best) - 3} more" if len(best) > 3 else ""
    return f"{names}{more} (objective {best[0].value:.4f}{f', a tie of {len(best)}' if len(best) > 1 else ''})"


def write_trials_csv(study: optuna.Study, path: Path) -> Path:
    """``trials.csv``: a row a trial (number, objective, parameters, state, duration).

    The objective is empty but for complete trials: Optuna keeps a pruned trial's last
    intermediate value as its value, the pruner's measure rather than an objective.
    """
    frame = study.trials_dataframe(attrs=("number", "value", "params", "state", "duration"))
    if len(frame):
        frame.loc[frame["state"] != "COMPLETE", "value"] = float("nan")
    frame.to_csv(path, index=False)
    return path


def summarize(study: optuna.Study, definition: StudyDefinition, s: StudySettings, runs: StudyRuns, parent: str,
              out_dir: Path) -> dict[str, Any]:
    """The answer, figures, plots, table and the parent's description; the summary document.

    The answer (:meth:`StudyDefinition.rankings`) is written once and shown everywhere: the
    parent's description, tags (``answer``, ``answer.verdict``, ``answer.best``) and metrics
    (``answer/<key>/<name>/<statistic>``, ``/low``, ``/high``), the study's figures, the
    Optuna study's user attributes (``answer``, ``ranking``, ``rankings``: what optuna-dashboard
    shows) and the document this returns (printed by the task).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    tally = counts(study)
    rankings = definition.rankings(study, s.config) if completed(study) else []
    docs = [r.as_dict() for r in rankings]
    best = optuna_best(study)
    doc: dict[str, Any] = {"study": s.name, "storage": s.storage, "parent_run_id": parent, **tally,
                           "answer": docs[0]["sentence"] if docs else None, "rankings": docs, "optuna_best": best}
    tags: dict[str, Any] = {f"trials.{k}": v for k, v in tally.items()}
    if definition.columns:
        tags[COLUMNS_TAG] = json.dumps(list(definition.columns))
    if docs:
        tags.update({"answer": docs[0]["sentence"], "answer.verdict": docs[0]["verdict"],
                     "answer.best": ", ".join(docs[0]["best"])})
        study.set_user_attr("answer", docs[0]["sentence"])
        study.set_user_attr("ranking", docs[0]["lines"])
        study.set_user_attr("rankings", docs)
        runs.log_metrics(parent, {k: v for r in rankings for k, v in r.metrics().items()})
    runs.log_artifact(parent, write_trials_csv(study, out_dir / "trials.csv"))
    figures = []
    if s.figures:
        for path in optuna_plots(study, out_dir / "optuna"):
            runs.log_artifact(parent, path, "optuna")
        for path in definition.summarize(study, s.config, out_dir, rankings):
            runs.log_artifact(parent, path, "figures")
            figures.append(f"figures/{path.name}")
    runs.log_json(parent, doc, "study.json")
    compare = compare_link(runs, parent)
    if compare is not None:
        tags[COMPARE_TAG] = compare[0]
    tags[NOTE_TAG] = study_note(study, definition, s.zero_shot_map, tally, compare, figures, rankings, best)
    runs.set_tags(parent, tags)
    return doc


def compare_link(runs: StudyRuns, parent: str) -> tuple[str, int] | None:
    """The compare view of the parent's training runs (the newest 100), and how many it shows."""
    train = [r for r in runs.children(parent) if r.data.tags.get(ROLE_TAG) == "train"][-100:]
    if not train:
        return None
    return compare_url([r.info.run_id for r in train], [runs.experiment_id]), len(train)
