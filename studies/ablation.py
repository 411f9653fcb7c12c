"""``study=ablation``: the paper's five variants x seeds (Figs. 9, 10, 11). A grid.

Each trial trains one variant on one seed on ``env.map`` (stopping once solved unless
``study.target_steps`` says otherwise), then runs the policy zero-shot on
``study.zero_shot_map``. Objective (for Optuna's plots; nothing is searched): frames to
solve as a share of the budget plus (1 - zero-shot coverage). A variant whose input cannot
be fed the zero-shot map (``original``'s full grid) is "not run" there: one log line, the
tag ``zeroshot`` on its run, "not run" in the tables and Fig. 10, and no coverage part in
its objective (it is left out of the ranking).

Figures: ``fig9_steps.png`` (steps per episode while training, per variant),
``fig10_tiles_left.png`` (zero-shot tiles left, the paper's ALL: 20),
``fig11_paths.png`` (each variant's zero-shot path, seed by seed the lowest), and
``ablation.md`` (the table).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig, OmegaConf

from components.env.maps.loader import load_map
from components.tracking.schema import FRAMES_SHARE
from pipeline.settings.command_line import CONF_DIR
from pipeline.settings.env import load_env, training_maps

from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult, completed
from pipeline.settings.errors import listed
from studies.figures import bars_figure, curves_figure, markdown_table, render_paths
from studies.runs import frames_share, mean, result_row, train_seed, without_paths

log = logging.getLogger(__name__)

#: The paper's Fig. 10: ALL(PPO), trained 10,000 episodes on 5x5, leaves 20 tiles of its 20x20 room.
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

    objective_text = ("frames to solve / budget (budget + 1 when never) + (1 - zero-shot coverage), lower is "
                      "better; a variant whose zero-shot is not run has no coverage part and is not ranked")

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
        # The objective adds (1 - coverage) only where the zero-shot ran: a policy that could
        # not be run is not scored as if it had cleaned nothing (the table marks it "not run").
        value = share
        if zero_shot:
            z = record["zero_shot"][zero_shot[0]]
            attrs["path"] = z["path"]
            value += 1.0 - z["coverage"]
        tags = {}
        if not_run:
            attrs["zero_shot_note"] = not_run
            tags["zeroshot"] = not_run
        row = result_row([record], str(s.zero_shot_map) if s.zero_shot_map else None, not_run)
        return TrialResult(value, {FRAMES_SHARE: share}, attrs, row=row, tags=tags)

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path) -> list[Path]:
        trials = completed(study)
        if not trials:
            return []
        variants = [v for v in cfg.study.variants if any(t.params["variant"] == v for t in trials)]
        by = {v: sorted((t for t in trials if t.params["variant"] == v), key=lambda t: t.params["seed"])
              for v in variants}
        out = [curves_figure({v: [t.user_attrs["seed_record"]["curve"] for t in ts] for v, ts in by.items()},
                             out_dir / "fig9_steps.png", f"Fig. 9 (ours): steps per episode on {cfg.env.map}",
                             note="paper: ALL has the fewest steps per episode")]
        zero = cfg.study.zero_shot_map
        rows = []
        for v, ts in by.items():
            recs = [t.user_attrs["seed_record"] for t in ts]
            zs = [r["zero_shot"].get(str(zero), {}) for r in recs]
            left = [z["reachable_tiles"] * (1 - z["coverage"]) for z in zs if z]
            zero_cells: list[Any] = [mean([z["coverage"] for z in zs if z]), mean(left),
                                     mean([z["steps"] for z in zs if z]), mean([z["distance_m"] for z in zs if z])]
            if zero and not any(zs):
                zero_cells = ["not run"] * 4
            rows.append([v, len(ts), sum(r["solved_at_frames"] is not None for r in recs),
                         mean([r["solved_at_frames"] for r in recs if r["solved_at_frames"] is not None]),
                         *zero_cells])
        head = ["variant", "seeds", "solved", "mean frames to solve", f"{zero} coverage", "tiles left",
                "steps", "distance m"]
        table = out_dir / "ablation.md"
        table.write_text(markdown_table(head, rows))
        out.append(table)
        if zero:
            zs = {v: [t.user_attrs["seed_record"]["zero_shot"].get(str(zero)) for t in ts] for v, ts in by.items()}
            left = {v: [z["reachable_tiles"] * (1 - z["coverage"]) for z in zl if z] for v, zl in zs.items()}
            out.append(bars_figure(left, out_dir / "fig10_tiles_left.png",
                                   f"Fig. 10 (ours): tiles left zero-shot on {zero}", "tiles left",
                                   paper=PAPER_TILES_LEFT))
            paths = {v: ts[0].user_attrs["path"] for v, ts in by.items() if "path" in ts[0].user_attrs}
            if paths:
                out.append(render_paths(str(zero), paths, out_dir / "fig11_paths.png",
                                        f"Fig. 11 (ours): zero-shot paths on {zero}"))
        return out
