"""What a study gives the runner (:mod:`pipeline.study.task`), and what a trial gets back.

A study is a ``StudyDefinition`` named by ``study.definition._target_``: its sampler and
pruner, its search space or grid (``suggest``), how one trial runs (``run_trial``) and the
study's own figures (``summarize``). The studies themselves live in ``studies/``, above
``pipeline/``: they derive each trial's config from the composed one and call the pipeline's
tasks (``pipeline.train.train``) with it; the runner never imports them (Hydra builds them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig

from components.tracking.study_runs import ROLE_TAG
from pipeline.study.ranking import Ranking, number, rank


@dataclass
class TrialContext:
    """One trial as its study sees it.

    Args:
        trial: the Optuna trial (``report`` feeds its pruner).
        cfg: the command's config (the ``study`` section included).
        params: the trial's parameters (``suggest``'s answer).
        parent_run_id: the study's parent MLflow run: the trial's runs nest under it.
        out_dir: the trial's folder (pictures, checkpoints' results).
        label: the trial's name, by what varies (``ablation-no_es-s0``, ``shaping-R2.43-s0``).
    """

    trial: optuna.Trial
    cfg: DictConfig
    params: dict[str, Any]
    parent_run_id: str
    out_dir: Path
    label: str = ""

    def report(self, value: float, step: int) -> None:
        """Report an intermediate value; stop the trial if the pruner says so."""
        self.trial.report(float(value), int(step))
        if self.trial.should_prune():
            raise optuna.TrialPruned(f"trial {self.trial.number} pruned at step {step} (value {value:.4g})")

    def run_name(self, seed: int) -> str:
        """The MLflow name of the trial's training run of ``seed``: the label, with that one seed."""
        head, sep, seeds = self.label.rpartition("-s")
        if sep and seeds == str(seed):
            return self.label
        return f"{head if sep else self.label}-s{seed}"

    def run_tags(self) -> dict[str, str]:
        """Tags of the trial's runs: which study, which trial (the summary and a retry find them by these)."""
        return {"study": str(self.cfg.study.name), "trial": str(self.trial.number), "trial_name": self.label,
                ROLE_TAG: "train"}


@dataclass
class TrialResult:
    """What a finished trial hands back: its objective, metrics for MLflow, attrs for Optuna.

    ``attrs`` land in the Optuna storage (JSON: curves, paths, per-seed numbers), where
    ``summarize`` finds them whichever worker ran the trial. ``row`` is the trial's line of
    the study's results table (e.g. ``studies.runs.result_row``); ``tags`` go on its runs.
    """

    value: float
    metrics: dict[str, float] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)
    artefacts: list[Path] = field(default_factory=list)
    row: dict[str, Any] = field(default_factory=dict)
    tags: dict[str, str] = field(default_factory=dict)


class StudyDefinition:
    """Base of the studies: TPE, no pruner, no grid; subclasses override what they need."""

    direction = "minimize"
    #: What the objective is, for the study's results table (lower is better).
    objective_text = "lower is better"
    #: ``study.*`` keys a later command of the same study may change: they add trials (a grid's
    #: axes: more seeds, more variants) or pick them (a search space), and change no trial's
    #: recipe. Any other difference from the stored study is refused
    #: (:func:`pipeline.settings.study.recipe_changes`).
    extends: tuple[str, ...] = ()
    #: Runs-table columns of what the study varies, beside the default ones (``params.`shaping.base```).
    columns: tuple[str, ...] = ()

    def check(self, cfg: DictConfig) -> None:
        """Refuse bad ``study.*`` values (ConfigError) before anything runs."""

    def grid(self, cfg: DictConfig) -> dict[str, list[Any]] | None:
        """The grid of a study that searches nothing (None: a searched study)."""
        return None

    def sampler(self, cfg: DictConfig, seed: int) -> optuna.samplers.BaseSampler:
        grid = self.grid(cfg)
        if grid is not None:
            return optuna.samplers.GridSampler(grid, seed=seed)
        return optuna.samplers.TPESampler(seed=seed)

    def pruner(self, cfg: DictConfig) -> optuna.pruners.BasePruner:
        return optuna.pruners.NopPruner()

    def initial_trials(self, cfg: DictConfig) -> list[dict[str, Any]]:
        """Parameters queued first when the study is created (e.g. the paper's own choice)."""
        return []

    def suggest(self, trial: optuna.Trial, cfg: DictConfig) -> dict[str, Any]:
        """The trial's parameters (by default: one categorical per grid axis)."""
        grid = self.grid(cfg) or {}
        return {name: trial.suggest_categorical(name, values) for name, values in grid.items()}

    def trial_label(self, params: dict[str, Any], cfg: DictConfig) -> str:
        """The trial's name, by what varies: ``<study>-<value>-...-s<seed>`` (``ablation-no_es-s0``)."""
        parts = [f"s{v}" if k == "seed" else _short(v) for k, v in params.items()]
        if "seed" not in params and cfg.study.get("seeds") is not None:
            parts.append("s" + ",".join(str(v) for v in cfg.study.seeds))
        return "-".join([str(cfg.study.name), *parts])

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        raise NotImplementedError

    def rankings(self, study: optuna.Study, cfg: DictConfig) -> list[Ranking]:
        """The study's answer (:func:`pipeline.study.ranking.rank`), the first one the headline.

        By default each scored trial on its own, by its objective (one value each); the studies
        rank what they vary over its seeds.
        """
        done = completed(study)
        apart = {trial_name(t): str(t.user_attrs["row"]["not_run"]) for t in done
                 if t.user_attrs.get("row", {}).get("not_run")}
        return [rank({trial_name(t): [t.value] for t in scored(study)}, what="trial", quantity="objective",
                     statistic="mean", lower_is_better=self.direction == "minimize", apart=apart, fmt=number(4),
                     key="objective")]

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path,
                  rankings: list[Ranking] | None = None) -> list[Path]:
        """The study's figures and table, written under ``out_dir`` (``rankings``: :meth:`rankings`' answer)."""
        return []


def _short(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def trial_name(t: optuna.trial.FrozenTrial) -> str:
    """A trial's name by what varies (its ``label`` attribute: ``ablation-no_es-s0``)."""
    return str(t.user_attrs.get("label", f"trial {t.number}"))


def objective_of(t: optuna.trial.FrozenTrial) -> float | None:
    """A trial's objective: its value when it completed, else None.

    Optuna stores a pruned trial's last intermediate value as its value (for the sampler):
    the pruner's measure (a greedy check's steps), not an objective, so it is never shown as one.
    """
    return t.value if t.state == optuna.trial.TrialState.COMPLETE else None


def pruned_step(t: optuna.trial.FrozenTrial) -> int | None:
    """The last step a pruned trial reported; None for any other trial (or one pruned before reporting)."""
    if t.state != optuna.trial.TrialState.PRUNED or not t.intermediate_values:
        return None
    return max(t.intermediate_values)


def pruned_at(t: optuna.trial.FrozenTrial) -> str | None:
    """Where a pruned trial stopped, in words (its last reported step and value); None otherwise."""
    step = pruned_step(t)
    if step is None:
        return None
    return f"pruned at step {step:,} (last reported value {t.intermediate_values[step]:.4g}, not an objective)"


def completed(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))


def scored(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    """The complete trials whose objective is whole (a "not run" part leaves a trial out of the ranking)."""
    return [t for t in completed(study) if not t.user_attrs.get("row", {}).get("not_run")]


def best_trials(study: optuna.Study, trials: list[optuna.trial.FrozenTrial] | None = None,
                rel_tol: float = 1e-9) -> list[optuna.trial.FrozenTrial]:
    """Every scored trial (of ``trials``, default :func:`scored`) at the best objective: more than one is a tie."""
    pool = [t for t in (scored(study) if trials is None else trials) if t.value is not None]
    if not pool:
        return []
    pick = min if study.direction == optuna.study.StudyDirection.MINIMIZE else max
    best = pick(t.value for t in pool)
    return [t for t in pool if math.isclose(t.value, best, rel_tol=rel_tol, abs_tol=1e-12)]
