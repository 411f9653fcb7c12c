"""``study=algorithms``: PPO against DQN and Dueling DQN on ``env.map`` (Fig. 5). A grid.

Each trial trains one algorithm (variant ``all``'s observation and rewards) on one seed
for ``study.frames`` frames (the whole budget, unless ``train.target_steps`` is set: then it
stops at the first solve). Objective: frames to solve as a share of the budget (budget + 1
when never).

The answer: the algorithms ranked by their median frames to solve over the seeds, with the
range and a verdict (:mod:`pipeline.study.ranking`).

Figures: ``fig5_steps.png`` (steps per episode while training, per algorithm, beside frames to
solve per algorithm) and ``algorithms.md`` (the ranking, then per algorithm: frames to solve
per seed (solved: :mod:`components.training.reports.solved`),
the frames of the first greedy check that cleaned every episode within ``study.solve_steps``
steps on average (read from the checks, so the recipe's runs train their whole budget), the
last sampled steps per episode, and the share of the last greedy check's episodes that
cleaned their room: on the recipe's bank of furnished 5x5 rooms, 32 random starts).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig

from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult
from pipeline.settings.errors import listed
from studies.figures import markdown_table
from studies.ranking_figure import ranking_figure
from components.tracking.schema import FRAMES_SHARE
from components.training.reports.solved import first_solve
from pipeline.study.ranking import Ranking
from studies.runs import by_param, frames_ranking, frames_share, mean, result_row, train_seed


class AlgorithmsStudy(StudyDefinition):
    """The algorithms grid; see the module docstring."""

    objective_text = ("frames to solve / budget (budget + 1 when never) of one algorithm on one seed, lower is "
                      "better; the answer ranks the algorithms by their median over the seeds")
    extends = ("algos", "seeds")

    def check(self, cfg: DictConfig) -> None:
        listed(cfg.study.algos, "study.algos", str)
        listed(cfg.study.seeds, "study.seeds", int)

    def grid(self, cfg: DictConfig) -> dict[str, list[Any]]:
        return {"algo": list(cfg.study.algos), "seed": list(cfg.study.seeds)}

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        frames = int(ctx.cfg.study.frames)
        record = train_seed(ctx, {"train": {"frames": frames}}, int(ctx.params["seed"]),
                            groups={"algo": str(ctx.params["algo"])})
        share = frames_share(record, frames)
        return TrialResult(share, {FRAMES_SHARE: share}, {"seed_record": record}, row=result_row([record], None))

    def rankings(self, study: optuna.Study, cfg: DictConfig) -> list[Ranking]:
        """Frames to solve per algorithm (median over the seeds; never = inf)."""
        return [frames_ranking(by_param(study, "algo", list(cfg.study.algos)), "algorithm", str(cfg.env.map))]

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path,
                  rankings: list[Ranking] | None = None) -> list[Path]:
        by = by_param(study, "algo", list(cfg.study.algos))
        if not by:
            return []
        rankings = rankings or self.rankings(study, cfg)
        out = [ranking_figure(rankings[0], out_dir / "fig5_steps.png", f"Fig. 5 (ours): training on {cfg.env.map}",
                              "frames to solve", curves={a: [t.user_attrs["seed_record"]["curve"] for t in ts]
                                                         for a, ts in by.items()},
                              note="paper: PPO converges fastest")]
        rows, target = [], float(cfg.study.get("solve_steps", 26))
        for a, ts in by.items():
            recs = [t.user_attrs["seed_record"] for t in ts]
            solved = [r["solved_at_frames"] for r in recs]
            steps = [r["last"].get("train/episode_steps", float("nan")) for r in recs]
            greedy = [r["checks"][-1][2] if r["checks"] else float("nan") for r in recs]
            first = [first_solve(r["checks"], target) for r in recs]
            rows.append([a, len(recs), sum(x is not None for x in solved),
                         ", ".join("-" if x is None else f"{x:,}" for x in solved),
                         ", ".join("-" if x is None else f"{x:,}" for x in first),
                         ", ".join(f"{x:.1f}" for x in steps),
                         ", ".join(f"{x:.2f}" for x in greedy), mean([r["frames"] for r in recs]),
                         mean([r["wall_s"] for r in recs])])
        table = out_dir / "algorithms.md"
        answer = f"## {rankings[0].title}\n\n{rankings[0].sentence}\n\n" + markdown_table(rankings[0].head,
                                                                                          rankings[0].rows())
        table.write_text(answer + "\n" + markdown_table(["algo", "seeds", "solved", "frames to solve (per seed)",
                                         f"first greedy check within {target:g} steps (per seed)",
                                         "last sampled steps (per seed)", "last greedy cleaned share (per seed)",
                                         "mean frames trained", "mean wall s"], rows))
        return [*out, table]
