"""``study=ablation``: the paper's five variants x seeds (Figs. 9, 10, 11). A grid.

Each trial trains one variant on one seed on ``env.map`` (the whole budget unless
``study.target_steps`` sets a step target, which also stops at the first solve), then runs
the policy zero-shot on ``study.zero_shot_map``. Objective (Optuna's, per trial; nothing is
searched): frames to solve as a share of the budget (budget + 1 when never), the paper's
Fig. 9 quantity, which every variant has.

The answer (:meth:`AblationStudy.rankings`): the variants ranked by their median frames to
solve over the seeds, with the range; then by their median zero-shot tiles left (Fig. 10).
A variant whose input cannot be fed the zero-shot map (``original``'s full grid) is "not
run" there: one log line, the tag ``zeroshot`` on its run, "not run" in the tables and
Fig. 10, and it is left out of the zero-shot ranking (it is not scored as 0 coverage).

Figures: ``fig9_steps.png`` (steps per episode while training, per variant, beside frames to
solve per variant), ``fig10_tiles_left.png`` (zero-shot tiles left, the paper's ALL: 20),
``fig11_paths.png`` (each variant's zero-shot path, seed by seed the lowest), and
``ablation.md`` (the rankings and the zero-shot numbers per variant).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from pathlib import Path
from statistics import median
from typing import Any

import optuna
from omegaconf import DictConfig, OmegaConf

from components.env.maps.loader import load_map
from components.evaluation.reports.report import PAPER_MAP
from components.tracking.schema import FRAMES_SHARE
from pipeline.settings.command_line import CONF_DIR
from pipeline.settings.env import load_env, training_maps

from pipeline.settings.errors import listed
from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult
from pipeline.study.ranking import Ranking, number, rank
from studies.figures import markdown_table, render_paths
from studies.ranking_figure import ranking_figure
from studies.runs import (by_param, first_zero_shot, frames_ranking, frames_share, result_row, train_seed,
                          without_paths)

log = logging.getLogger(__name__)

#: The paper's Fig. 10: ALL(PPO), trained 10,000 episodes on 5x5, leaves 20 tiles of its 20x20 room (marked on
#: living20, our stand-in for that room, only).
PAPER_TILES_LEFT = {"all": 20.0}


def transfers(cfg: DictConfig, variant: str, target: str) -> bool:
    """Whether ``variant``'s policy can run on ``target``: a full-grid input only on the same shape."""
    node = OmegaConf.load(CONF_DIR / "variant" / f"{variant}.yaml")
    if not any(str(t.get("_target_", "")).endswith("FullGridObservation") for t in node.transforms):
        return True
    rooms = training_maps(load_env(cfg.env, str(cfg.device)), int(cfg.seed))  # a room, a file or the generated bank
    shapes = {m.obstacles.shape for m in rooms}
    return shapes == {load_map(target).obstacles.shape}


class AblationStudy(StudyDefinition):
    """The variants grid; see the module docstring."""

    objective_text = ("frames to solve / budget (budget + 1 when never) of one variant on one seed, lower is "
                      "better; the answer ranks the variants by their median over the seeds")
    extends = ("variants", "seeds")

    def check(self, cfg: DictConfig) -> None:
        listed(cfg.study.variants, "study.variants", str)
        listed(cfg.study.seeds, "study.seeds", int)

    def grid(self, cfg: DictConfig) -> dict[str, list[Any]]:
        return {"variant": list(cfg.study.variants), "seed": list(cfg.study.seeds)}

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        s, budget, variant = ctx.cfg.study, int(ctx.cfg.train.frames), str(ctx.params["variant"])
        overrides = {} if s.target_steps is None else {"train": {"target_steps": s.target_steps}}
        zero_shot = [str(s.zero_shot_map)] if s.zero_shot_map else []
        not_run = None
        if zero_shot and not transfers(ctx.cfg, variant, zero_shot[0]):
            # A full-grid input is as large as its training map: it cannot run on another size.
            not_run = (f"not run: the {variant} input is sized by {ctx.cfg.env.map}, so its policy cannot "
                       f"read {zero_shot[0]}")
            log.warning("%s: zero-shot on %s %s", ctx.label, zero_shot[0], not_run)
            zero_shot = []
        record = train_seed(ctx, overrides, int(ctx.params["seed"]), zero_shot=zero_shot,
                            episodes=int(s.zero_shot_episodes), groups={"variant": variant})
        share = frames_share(record, budget)
        attrs: dict[str, Any] = {"seed_record": without_paths(record)}
        if zero_shot:
            attrs["path"] = first_zero_shot(record)["path"]
        tags = {}
        if not_run:
            attrs["zero_shot_note"] = not_run
            tags["zeroshot"] = not_run
        row = result_row([record], str(s.zero_shot_map) if s.zero_shot_map else None, not_run)
        row.pop("not_run", None)  # the objective is whole: the trial is ranked; only the zero-shot part is apart
        return TrialResult(share, {FRAMES_SHARE: share}, attrs, row=row, tags=tags)

    def by_variant(self, study: optuna.Study, cfg: DictConfig) -> dict[str, list[optuna.trial.FrozenTrial]]:
        return by_param(study, "variant", list(cfg.study.variants))

    def rankings(self, study: optuna.Study, cfg: DictConfig) -> list[Ranking]:
        """Frames to solve per variant (median over the seeds; never = inf), then zero-shot tiles left."""
        by = self.by_variant(study, cfg)
        records = {v: [t.user_attrs["seed_record"] for t in ts] for v, ts in by.items()}
        solve = frames_ranking(by, "variant", str(cfg.env.map))
        zero = cfg.study.zero_shot_map
        if not zero:
            return [solve]
        zs = {v: [first_zero_shot(r) for r in recs] for v, recs in records.items()}
        left = {v: [tiles_left(z) for z in zl if z] for v, zl in zs.items()}
        apart = {v: str(by[v][0].user_attrs.get("zero_shot_note", "not run")) for v, zl in zs.items() if not any(zl)}
        return [solve, rank({v: x for v, x in left.items() if x}, what="variant",
                            quantity=f"zero-shot tiles left on {zero}", apart=apart, fmt=number(1),
                            key="zeroshot_tiles_left")]

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path,
                  rankings: list[Ranking] | None = None) -> list[Path]:
        by = self.by_variant(study, cfg)
        if not by:
            return []
        rankings = rankings or self.rankings(study, cfg)
        curves = {v: [t.user_attrs["seed_record"]["curve"] for t in ts] for v, ts in by.items()}
        out = [ranking_figure(rankings[0], out_dir / "fig9_steps.png", f"Fig. 9 (ours): training on {cfg.env.map}",
                              "frames to solve", curves=curves, note="paper: ALL has the fewest steps per episode")]
        zero = cfg.study.zero_shot_map
        table = out_dir / "ablation.md"
        parts = [f"## {r.title}\n\n{r.sentence}\n\n" + markdown_table(r.head, r.rows()) for r in rankings]
        if zero:
            parts.append(markdown_table(["variant", "seeds", f"{zero} coverage (median)", "steps (median)",
                                         "distance m (median)"], zero_shot_rows(by)))
            out.append(ranking_figure(rankings[1], out_dir / "fig10_tiles_left.png",
                                      f"Fig. 10 (ours): zero-shot on {zero}", "tiles left",
                                      paper=PAPER_TILES_LEFT if str(zero) == PAPER_MAP else None))
            paths = {v: ts[0].user_attrs["path"] for v, ts in by.items() if "path" in ts[0].user_attrs}
            if paths:
                out.append(render_paths(str(zero), paths, out_dir / "fig11_paths.png",
                                        f"Fig. 11 (ours): zero-shot paths on {zero}"))
        table.write_text("\n".join(parts))
        return [*out, table]


def tiles_left(zero_shot: Mapping[str, Any]) -> float:
    """Tiles a zero-shot episode left dirty (mean over its episodes): Fig. 10's quantity."""
    return float(zero_shot["reachable_tiles"]) * (1.0 - float(zero_shot["coverage"]))


def zero_shot_rows(by: Mapping[str, list[optuna.trial.FrozenTrial]]) -> list[list[Any]]:
    """Per variant: its seeds and the median zero-shot coverage, steps and distance ("not run" where it did not)."""
    rows = []
    for v, ts in by.items():
        zs = [first_zero_shot(t.user_attrs["seed_record"]) for t in ts]
        zs = [z for z in zs if z]
        cells: list[Any] = [median([z[k] for z in zs]) for k in ("coverage", "steps", "distance_m")] if zs else \
            ["not run"] * 3
        rows.append([v, len(ts), *cells])
    return rows
