"""One seed of a trial: train with the trial's overrides, then evaluate the policy zero-shot.

Every seed is an ordinary training run (``pipeline.train.train``), nested in MLflow under
the trial's run. What the study's figures need later (the steps-per-episode curve, the
zero-shot numbers and path) comes back as plain JSON, to be stored with the trial.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig, OmegaConf, open_dict

from pipeline.settings.command_line import CONF_DIR, group_options
from pipeline.settings.errors import ConfigError
from pipeline.evaluate.zero_shot import ZeroShot, evaluate_trained
from pipeline.train import describe_run, train
from pipeline.study.definition import TrialContext, completed
from pipeline.study.ranking import Ranking, number, rank

#: The greedy check's steps, as the training loop logs them (the pruner's signal), and whether it cleaned.
GREEDY_STEPS, GREEDY_CLEANED = "greedy/steps", "greedy/cleaned_all"
#: Last-iteration metrics kept with a seed's record.
LAST = ("train/episode_steps", "train/cleaned_all", "losses/entropy", "greedy/steps", "greedy/cleaned_all")
#: Per-planner numbers kept from a zero-shot evaluation (the path is kept apart).
KEPT = ("cleaned_all", "coverage", "steps", "distance_m", "rotations", "collisions", "revisits")


def with_groups(cfg: DictConfig, groups: Mapping[str, str]) -> DictConfig:
    """``cfg`` with config-group options swapped, as ``variant=no_rs algo=dqn`` would on the command line."""
    out = cfg.copy()
    for group, option in groups.items():
        options = group_options(group)
        if option not in options:
            raise ConfigError(f"study: {group} expected one of {options}, got {option!r}")
        OmegaConf.update(out, group, OmegaConf.load(CONF_DIR / group / f"{option}.yaml"), merge=False)
    return out


def seed_config(ctx: TrialContext, overrides: Mapping[str, Any], seed: int, zero_shot: Sequence[str],
                episodes: int, groups: Mapping[str, str] | None = None) -> DictConfig:
    """The trial's config for one seed: group options, overrides, the seed, nesting, zero-shot maps.

    The zero-shot episodes are capped at ``study.zero_shot_steps_per_tile`` steps a reachable
    tile (unless ``eval.max_steps`` sets a cap): a policy that needs more has not learned to
    clean, and an untrained one would play ``living20`` to ``eval.max_steps_per_tile``'s
    17,050 steps, a minute a trial.
    """
    s = ctx.cfg.study
    out = OmegaConf.merge(with_groups(ctx.cfg, groups or {}), dict(overrides), {
        "seed": int(seed),
        "tracking": {"experiment": str(s.experiment), "run_suffix": f"-{s.name}-t{ctx.trial.number}",
                     "run_name": ctx.run_name(int(seed))},
        "train": {"eval_maps": list(zero_shot), "eval_planners": [], "eval_episodes": int(episodes),
                  "resume": False, "progress": False},
        "eval": {"pictures": False, "max_steps_per_tile": int(s.zero_shot_steps_per_tile)},
    })
    with open_dict(out):  # tracking.tags is an open mapping (the config's default is {})
        out.tracking.tags = ctx.run_tags()
    return out


def frames_share(summary: Mapping[str, Any], budget: int) -> float:
    """Frames until solved (:mod:`components.training.reports.solved`) as a share of the budget;
    ``(budget + 1) / budget`` when never solved."""
    solved = summary.get("solved_at_frames")
    return float(solved) / budget if solved is not None else (budget + 1) / budget


def train_seed(ctx: TrialContext, overrides: Mapping[str, Any], seed: int, *, zero_shot: Sequence[str] = (),
               episodes: int = 1, on_metrics: Callable[[dict[str, float], int], None] | None = None,
               groups: Mapping[str, str] | None = None) -> dict[str, Any]:
    """Train one seed, evaluate it zero-shot on ``zero_shot``; the seed's JSON record."""
    cfg = seed_config(ctx, overrides, seed, zero_shot, episodes, groups)
    curve: list[list[float]] = []
    checks: list[list[float]] = []

    def hook(metrics: dict[str, float], frames: int) -> None:
        if "train/episode_steps" in metrics:
            curve.append([frames, round(metrics["train/episode_steps"], 2)])
        if GREEDY_CLEANED in metrics:  # greedy/steps only when it cleaned (else None: capped)
            checks.append([frames, metrics.get(GREEDY_STEPS), metrics[GREEDY_CLEANED]])
        if on_metrics is not None:
            on_metrics(metrics, frames)

    result = train(cfg, parent_run_id=ctx.parent_run_id, on_metrics=hook)
    summary, tracker = result["summary"], result["tracker"]
    try:
        zeroshot = evaluate_trained(result["settings"], Path(summary["checkpoint"]), ctx.out_dir / f"s{seed}",
                                    tracker, obs_dim=result["trainer"].obs_dim,
                                    frames=summary["frames"]) if zero_shot else ZeroShot()
        docs = zeroshot.documents
        describe_run(tracker, summary, zeroshot, result["settings"])
        tracker.finish()
    except BaseException:
        tracker.finish("FAILED")
        raise
    zero = {}
    for doc in docs:
        policy = next(p for p in doc["planners"] if p["planner"] == "policy")
        zero[str(doc["map"])] = {**{k: float(policy[k]) for k in KEPT}, "path": policy["path"],
                                 "reachable_tiles": int(doc["reachable_tiles"]),
                                 "lower_bound_m": float(doc["lower_bound_m"])}
    return {"seed": int(seed), "run_id": summary["run_id"], "frames": summary["frames"],
            "solved_at_frames": summary["solved_at_frames"], "wall_s": summary["wall_s"],
            "checkpoint": summary["checkpoint"], "curve": curve, "checks": checks, "zero_shot": zero,
            "last": {k: v for k, v in summary["metrics"].items() if k in LAST}}


def mean(values: Sequence[float]) -> float:
    values = list(values)
    return sum(values) / len(values) if values else float("nan")


def result_row(records: Sequence[Mapping[str, Any]], zero_map: str | None,
               not_run: str | None = None) -> dict[str, Any]:
    """A trial's line of the study's results table, from its seeds' records.

    ``frames_to_solve`` is the mean over the seeds that solved (``None``: none did),
    ``solved`` says how many did; the zero-shot numbers are ``"not run"`` (and ``not_run``
    says why) when the trial could not run its policy on ``zero_map``.
    """
    solved = [r["solved_at_frames"] for r in records if r["solved_at_frames"] is not None]
    row: dict[str, Any] = {"frames_to_solve": mean(solved) if solved else None,
                           "solved": f"{len(solved)}/{len(records)}"}
    if zero_map:
        zs = [first_zero_shot(r) for r in records]
        if not_run or not all(zs):
            row.update(zeroshot_coverage="not run", zeroshot_distance_m="not run", not_run=not_run or "not run")
        else:
            row.update(zeroshot_coverage=mean([z["coverage"] for z in zs]),
                       zeroshot_distance_m=mean([z["distance_m"] for z in zs]))
    return row


def by_param(study: optuna.Study, name: str, order: Sequence[Any]) -> dict[Any, list[optuna.trial.FrozenTrial]]:
    """A grid's complete trials grouped by the value of param ``name``: ``order``'s values first (those the
    study asks for), then any other stored, each group by seed."""
    trials = completed(study)
    values = [v for v in order if any(t.params[name] == v for t in trials)]
    values += sorted({t.params[name] for t in trials} - set(values), key=str)
    return {v: sorted((t for t in trials if t.params[name] == v), key=lambda t: t.params.get("seed", 0))
            for v in values}


def frames_ranking(groups: Mapping[Any, Sequence[optuna.trial.FrozenTrial]], what: str, where: str,
                   key: str = "frames_to_solve") -> Ranking:
    """Frames to solve per group (each trial's ``seed_record``; never solved: ``inf``), by the median over the seeds."""
    values = {str(g): [math.inf if t.user_attrs["seed_record"]["solved_at_frames"] is None
                       else t.user_attrs["seed_record"]["solved_at_frames"] for t in ts] for g, ts in groups.items()}
    return rank(values, what=what, quantity=f"frames to solve on {where}", fmt=number(0), key=key)


def first_zero_shot(record: Mapping[str, Any]) -> dict[str, Any] | None:
    """A seed's zero-shot numbers on its first zero-shot room (a map file is keyed by its room's name), or None."""
    return next(iter(record["zero_shot"].values()), None)


def without_paths(seed_record: Mapping[str, Any]) -> dict[str, Any]:
    """A seed's record minus the zero-shot paths (long; a study keeps the one it draws)."""
    zero = {m: {k: v for k, v in d.items() if k != "path"} for m, d in seed_record["zero_shot"].items()}
    return {**seed_record, "zero_shot": zero}
