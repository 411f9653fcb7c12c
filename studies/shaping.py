"""``study=shaping``: Optuna TPE over the stacked-value base R (the paper: 1.5, set by hand).

Search space: ``shaping.base`` uniform in ``[study.base_low, study.base_high]``.

Objective (lower is better), from unshaped numbers only, since R rescales the shaped
return: the mean over ``study.seeds`` of

    frames until the greedy policy first solves env.map / train.frames  (budget + 1 when never)
  + (1 - zero-shot coverage on study.zero_shot_map)

``study.zero_shot_map`` is a room or map file, or a suite (``suite:dev``, the default: R is
tuned on rooms nobody evaluates the project with, never on ``living20`` or ``suite:test``),
of which the first ``study.zero_shot_rooms`` rooms are played; the coverage is their mean.

Solved (:mod:`components.training.reports.solved`): a greedy check cleans every training room within
``study.target_steps`` steps; each seed trains its whole budget all the same
(``train.stop_when_solved=false``), so the zero-shot rooms see the policy the recipe ships.

The answer (:meth:`ShapingStudy.rankings`): the trials' R ranked by their objective (the mean
over the seeds, Optuna's value too), each with its range over the seeds and a verdict (best,
a tie, or no clear winner when the ranges overlap).

Pruning: every greedy check during training reports its steps (capped at
``study.eval_max_steps``) at the trial's frame count so far (seed after seed), and a
``MedianPruner`` stops a trial that is behind the median of earlier trials there.

Figure: the objective and its two parts against R, the paper's 1.5 marked, the verdict as
the caption.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from omegaconf import DictConfig, ListConfig  # noqa: E402

from components.env.maps.errors import MapError  # noqa: E402
from components.env.maps.suites import is_suite, suite_rooms  # noqa: E402
from components.env.maps.text_format import write_text  # noqa: E402
from pipeline.settings.errors import ConfigError  # noqa: E402
from components.tracking.schema import FRAMES_SHARE, SOLVED_SEEDS  # noqa: E402
from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult, completed  # noqa: E402
from pipeline.study.ranking import Ranking, number, rank  # noqa: E402
from pipeline.settings.errors import listed  # noqa: E402
from studies.runs import (GREEDY_CLEANED, GREEDY_STEPS, frames_share, mean, result_row,  # noqa: E402
                          train_seed, without_paths)

PAPER_R = 1.5


def zero_shot_maps(spec: str | None, rooms: int, folder: Path) -> list[str]:
    """The maps a trial's policies play zero-shot: ``spec`` itself, or a suite's first ``rooms``
    rooms written to ``folder`` as text maps (the evaluation reads map files or built-in names)."""
    if not spec:
        return []
    if not is_suite(spec):
        return [str(spec)]
    picked = suite_rooms(str(spec))[:rooms]
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for room in picked:
        path = folder / f"{room.name}.txt"
        write_text(room, path)
        paths.append(str(path))
    return paths


class ShapingStudy(StudyDefinition):
    """Tune R; see the module docstring for the objective and the pruner."""

    objective_text = ("mean over the seeds of frames to solve / budget (budget + 1 when never) + "
                      "(1 - zero-shot coverage), lower is better")
    extends = ("base_low", "base_high", "paper_first", "first_values", "pruner")
    columns = ("params.`shaping.base`",)

    def check(self, cfg: DictConfig) -> None:
        s = cfg.study
        listed(s.seeds, "study.seeds", int)
        low, high = s.base_low, s.base_high
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (low, high)) or not 0 < low < high:
            raise ConfigError(f"study.base_low/base_high: expected 0 < low < high, got {low!r}, {high!r}")
        values = s.get("first_values") or []
        if not isinstance(values, (list, tuple, ListConfig)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            raise ConfigError(f"study.first_values: expected a list of R values, got {values!r}")
        rooms = s.get("zero_shot_rooms", 1)
        if isinstance(rooms, bool) or not isinstance(rooms, int) or rooms < 1:
            raise ConfigError(f"study.zero_shot_rooms: expected an int >= 1, got {rooms!r}")
        if is_suite(s.zero_shot_map):
            try:
                suite_rooms(str(s.zero_shot_map))
            except MapError as err:
                raise ConfigError(f"study.zero_shot_map: {err}") from err

    def pruner(self, cfg: DictConfig) -> optuna.pruners.BasePruner:
        p = cfg.study.pruner
        return optuna.pruners.MedianPruner(n_startup_trials=int(p.n_startup_trials),
                                           n_warmup_steps=int(p.n_warmup_frames))

    def initial_trials(self, cfg: DictConfig) -> list[dict[str, Any]]:
        """The paper's R = 1.5 first (when in range), so the study measures it beside its own picks."""
        s = cfg.study
        first = [PAPER_R] if bool(s.paper_first) else []
        first += [float(v) for v in s.get("first_values") or [] if float(v) not in first]
        return [{"shaping.base": v} for v in first if s.base_low <= v <= s.base_high]

    def suggest(self, trial: optuna.Trial, cfg: DictConfig) -> dict[str, Any]:
        s = cfg.study
        return {"shaping.base": trial.suggest_float("shaping.base", float(s.base_low), float(s.base_high))}

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        s, budget = ctx.cfg.study, int(ctx.cfg.train.frames)
        # Trained for the whole budget (train.episodes: the recipe), not stopped at the first solve:
        # the zero-shot rooms see the policy the recipe ships.
        overrides = {"shaping": {"base": ctx.params["shaping.base"]},
                     "train": {"target_steps": s.target_steps, "stop_when_solved": False,
                               "eval_max_steps": int(s.eval_max_steps)}}
        zero_shot = zero_shot_maps(s.zero_shot_map, int(s.get("zero_shot_rooms", 1)), ctx.out_dir)
        seeds = []
        for k, seed in enumerate(s.seeds):
            def report(metrics: dict[str, float], frames: int, offset: int = k * budget) -> None:
                if GREEDY_CLEANED in metrics:  # a capped check logs no steps: it counts at the cap
                    ctx.report(metrics.get(GREEDY_STEPS, float(s.eval_max_steps)), offset + frames)
            seeds.append(train_seed(ctx, overrides, int(seed), zero_shot=zero_shot,
                                    episodes=int(s.zero_shot_episodes), on_metrics=report))
        shares = [frames_share(r, budget) for r in seeds]
        covers = [mean([d["coverage"] for d in r["zero_shot"].values()]) if zero_shot else 1.0 for r in seeds]
        solve, coverage = mean(shares), mean(covers)
        metrics = {FRAMES_SHARE: solve, SOLVED_SEEDS: sum(r["solved_at_frames"] is not None for r in seeds)}
        attrs = {"seeds": [without_paths(r) for r in seeds], "frames_share": solve, "zero_shot_coverage": coverage,
                 "seed_objectives": [a + 1.0 - c for a, c in zip(shares, covers)]}
        row = result_row(seeds, None)
        if zero_shot:
            played = [d for r in seeds for d in r["zero_shot"].values()]
            row.update(zeroshot_coverage=coverage, zeroshot_distance_m=mean([d["distance_m"] for d in played]),
                       zeroshot_rotations=mean([d["rotations"] for d in played]),
                       zeroshot_cleaned=f"{sum(d['cleaned_all'] == 1.0 for d in played)}/{len(played)}")
        return TrialResult(mean(attrs["seed_objectives"]), metrics, attrs, row=row)

    def trial_label(self, params: dict[str, Any], cfg: DictConfig) -> str:
        """``shaping-R<base>-s<seeds>`` (``shaping-R2.43-s0``)."""
        return f"shaping-R{params['shaping.base']:.3g}-s" + ",".join(str(v) for v in cfg.study.seeds)

    def rankings(self, study: optuna.Study, cfg: DictConfig) -> list[Ranking]:
        """Each trial's R by its objective: the mean over its seeds (Optuna's value), with their range."""
        values = {r_name(t): t.user_attrs.get("seed_objectives", [t.value]) for t in completed(study)}
        return [rank(values, what="R", quantity="objective", statistic="mean", fmt=number(4), key="objective")]

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path,
                  rankings: list[Ranking] | None = None) -> list[Path]:
        trials = completed(study)
        if not trials:
            return []
        rankings = rankings or self.rankings(study, cfg)
        r = [t.params["shaping.base"] for t in trials]
        parts = [("objective (mean over seeds)", [t.value for t in trials]),
                 ("frames to solve / budget", [t.user_attrs.get("frames_share") for t in trials]),
                 (f"zero-shot coverage ({cfg.study.zero_shot_map})", [t.user_attrs.get("zero_shot_coverage")
                                                                      for t in trials])]
        fig, axes = plt.subplots(1, 3, figsize=(12, 4.0))
        for ax, (label, values) in zip(axes, parts):
            ax.scatter(r, values, c=[t.number for t in trials], cmap="viridis")
            ax.axvline(PAPER_R, color="tab:red", ls="--", label="paper: R = 1.5")
            ax.set_xlabel("shaping base R")
            ax.set_title(label)
        for t in trials:  # each seed's objective: the spread the verdict reads
            seeds = t.user_attrs.get("seed_objectives", [])
            if seeds:
                axes[0].plot([t.params["shaping.base"]] * 2, [min(seeds), max(seeds)], color="gray", lw=1)
        axes[0].legend()
        fig.suptitle(f"study=shaping: {len(trials)} trials")
        fig.text(0.01, 0.01, textwrap.fill(rankings[0].sentence, 160), fontsize=8, color="dimgray", va="bottom")
        fig.tight_layout(rect=(0, 0.08, 1, 1))
        path = out_dir / "shaping_R.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return [path]


def r_name(t: optuna.trial.FrozenTrial) -> str:
    """A trial's R as the ranking names it: ``1.5 (trial 0)`` (two trials may draw nearly the same R)."""
    return f"{t.params['shaping.base']:.3g} (trial {t.number})"
