"""``task=study``: an Optuna study over the shaping base R, every trial a tracked training run.

Each trial trains with ``shaping.base`` drawn from ``study.base_low..study.base_high`` and
scores the run by ``study.metric`` (default: frames until the greedy policy solved the
training map; the budget plus one when it never did, so unsolved trials rank last). The
study lives in ``study.storage`` (SQLite locally; a PostgreSQL URL lets many workers share
it), so a study can be stopped and continued, or run by several processes at once.
"""

from __future__ import annotations

import logging
from typing import Any

import optuna
from omegaconf import DictConfig, OmegaConf

from pipeline.errors import ConfigError
from pipeline.train import train

log = logging.getLogger(__name__)
METRICS = ("frames_to_solve", "eval_steps")


def trial_score(summary: dict[str, Any], metric: str, budget: int) -> float:
    """The number a trial is ranked by (lower is better)."""
    if metric == "frames_to_solve":
        solved = summary.get("solved_at_frames")
        return float(solved) if solved is not None else float(budget + 1)
    return float(summary["metrics"].get("greedy/steps", float("inf")))


def study_task(cfg: DictConfig) -> dict[str, Any]:
    """Run ``study.n_trials`` trials (added to the stored study) and return the best."""
    s = cfg.study
    if s.metric not in METRICS:
        raise ConfigError(f"study.metric: expected one of {list(METRICS)}, got {s.metric!r}")
    if not 0 < float(s.base_low) < float(s.base_high):
        raise ConfigError(f"study.base_low/base_high: expected 0 < low < high, got {s.base_low}, {s.base_high}")
    study = optuna.create_study(storage=str(s.storage), study_name=str(s.name), direction="minimize",
                                load_if_exists=True, sampler=optuna.samplers.TPESampler(seed=int(cfg.seed)))

    def objective(trial: optuna.Trial) -> float:
        trial_cfg = OmegaConf.merge(cfg, {"shaping": {"base": trial.suggest_float("shaping.base", float(s.base_low),
                                                                                  float(s.base_high))},
                                          "train": {"target_steps": float(s.target_steps)},
                                          "tracking": {"experiment": f"{cfg.tracking.experiment}-{s.name}",
                                                       "run_suffix": f"-{s.name}-t{trial.number}"}})
        result = train(trial_cfg)
        result["tracker"].set_tags({"study": s.name, "trial": trial.number})
        result["tracker"].finish()
        score = trial_score(result["summary"], str(s.metric), int(cfg.train.frames))
        trial.set_user_attr("run_id", result["summary"]["run_id"])
        return score

    study.optimize(objective, n_trials=int(s.n_trials))
    best = {"study": s.name, "best_shaping_base": study.best_params["shaping.base"], "best_score": study.best_value,
            "trials": len(study.trials)}
    print(f"study {s.name}: best shaping.base = {best['best_shaping_base']:.3f} "
          f"({s.metric} = {best['best_score']:.0f}) after {best['trials']} trials")
    return best
