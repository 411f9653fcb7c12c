"""What a study module gives the runner (``pipeline/study.py``), and what a trial gets back.

A study is a ``StudyDefinition`` named by ``study.definition._target_``: its sampler and
pruner, its search space or grid (``suggest``), how one trial runs (``run_trial``) and the
study's own figures (``summarize``). Studies sit beside ``pipeline/``: like it they read the
Hydra config and call the pipeline's tasks (``pipeline.train.train``) with trial overrides.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig

from pipeline.errors import ConfigError


@dataclass
class TrialContext:
    """One trial as its study sees it.

    Args:
        trial: the Optuna trial (``report`` feeds its pruner).
        cfg: the command's config (the ``study`` section included).
        params: the trial's parameters (``suggest``'s answer).
        run_id: the trial's MLflow run (nested under the study's parent run).
        out_dir: the trial's folder (pictures, checkpoints' results).
    """

    trial: optuna.Trial
    cfg: DictConfig
    params: dict[str, Any]
    run_id: str
    out_dir: Path

    def report(self, value: float, step: int) -> None:
        """Report an intermediate value; stop the trial if the pruner says so."""
        self.trial.report(float(value), int(step))
        if self.trial.should_prune():
            raise optuna.TrialPruned(f"trial {self.trial.number} pruned at step {step} (value {value:.4g})")


@dataclass
class TrialResult:
    """What a finished trial hands back: its objective, metrics for MLflow, attrs for Optuna.

    ``attrs`` land in the Optuna storage (JSON: curves, paths, per-seed numbers), where
    ``summarize`` finds them whichever worker ran the trial.
    """

    value: float
    metrics: dict[str, float] = field(default_factory=dict)
    attrs: dict[str, Any] = field(default_factory=dict)
    artefacts: list[Path] = field(default_factory=list)


class StudyDefinition:
    """Base of the studies: TPE, no pruner, no grid; subclasses override what they need."""

    direction = "minimize"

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

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        raise NotImplementedError

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path) -> list[Path]:
        """The study's figures and table, written under ``out_dir``."""
        return []


def listed(value: Any, key: str, kind: type | tuple[type, ...] = (int, str)) -> list[Any]:
    """``value`` as a non-empty list of ``kind``; else ConfigError naming ``key``."""
    items = list(value) if value is not None and not isinstance(value, (str, int, float)) else None
    if not items or any(isinstance(v, bool) or not isinstance(v, kind) for v in items):
        raise ConfigError(f"{key}: expected a non-empty list, e.g. [0, 1, 2], got {value!r}")
    return items


def completed(study: optuna.Study) -> list[optuna.trial.FrozenTrial]:
    return study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
