"""``study=table1``: every planner and the trained policy on ``living20`` and every built-in
room (the paper's Table I, and the same table on more rooms). A grid over maps.

The policy is ``study.checkpoint``; when null, one is trained here once (``variant`` on
``env.map``, seed 0, run ``...-table1-policy``) and reused by every trial and rerun. Each
trial runs ``study.planners`` and the policy for ``study.episodes`` episodes on one map.
Objective (for Optuna's plots): the policy's share of tiles left dirty.

Figures: ``table1.md`` (per map and planner; the paper's numbers beside living20) and
``table1_distance.png`` (distance over the map's lower bound, log scale).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import optuna
from omegaconf import DictConfig, OmegaConf

from components.env.maps.loader import load_map
from components.evaluation.reports.report import PAPER_MAP, PAPER_TABLE_I
from components.tracking.schema import planner_metrics
from pipeline.evaluate import evaluate_map
from pipeline.settings.evaluate import episode_cap
from pipeline.settings.load import load_settings
from pipeline.train import train
from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult, completed
from pipeline.settings.errors import listed
from studies.figures import bars_figure, markdown_table

KEPT = ("cleaned_all", "coverage", "steps", "distance_m", "rotations", "collisions", "revisits", "capped")


def policy_checkpoint(ctx: TrialContext) -> Path:
    """``study.checkpoint``, or the study's own policy (trained on the first call, then reused)."""
    s = ctx.cfg.study
    if s.checkpoint is not None:
        path = Path(str(s.checkpoint))
        if not path.is_file():
            raise FileNotFoundError(f"study.checkpoint: no checkpoint at {str(path)!r}")
        return path
    cfg = OmegaConf.merge(ctx.cfg, {"seed": 0, "tracking": {"experiment": str(s.experiment),
                                                            "run_suffix": "-table1-policy"},
                                    "train": {"resume": False, "progress": False}})
    marker = Path(str(cfg.train.checkpoint_dir)) / f"{load_settings(cfg, study=False).run_key}.path"  # the policy
    if marker.is_file() and Path(marker.read_text().strip()).is_file():
        return Path(marker.read_text().strip())
    result = train(cfg, parent_run_id=ctx.parent_run_id)
    result["tracker"].finish()
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(result["summary"]["checkpoint"])
    return Path(result["summary"]["checkpoint"])


class Table1Study(StudyDefinition):
    """The maps grid; see the module docstring."""

    objective_text = "the policy's share of tiles left dirty, lower is better"
    extends = ("maps",)

    def check(self, cfg: DictConfig) -> None:
        listed(cfg.study.maps, "study.maps", str)
        listed(cfg.study.planners, "study.planners", str)

    def grid(self, cfg: DictConfig) -> dict[str, list[Any]]:
        return {"map": list(cfg.study.maps)}

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        s, name = ctx.cfg.study, str(ctx.params["map"])
        gmap = load_map(name)
        settings = load_settings(ctx.cfg, study=False)
        checkpoint = str(policy_checkpoint(ctx))
        planners = settings.planners.build(["policy", *s.planners], checkpoint=checkpoint)
        doc = evaluate_map(gmap, planners, env=settings.env.with_start(settings.train.eval_start),
                           episodes=int(s.episodes), max_steps=episode_cap(settings.eval, settings.env, gmap,
                                                                           env_override=False),
                           seed=settings.seed, out_dir=ctx.out_dir, label=name, echo=None)
        rows = {p["planner"]: {k: float(p[k]) for k in KEPT} for p in doc["planners"]}
        info = {k: doc[k] for k in ("height", "width", "reachable_tiles", "lower_bound_m")}
        # One schema: the policy's numbers as eval/* (the planners' are in results.json and the table).
        metrics = planner_metrics(doc, "policy")
        pictures = sorted(ctx.out_dir.glob("path_*.png"))
        row = {"zeroshot_coverage": rows["policy"]["coverage"], "zeroshot_distance_m": rows["policy"]["distance_m"]}
        return TrialResult(1.0 - rows["policy"]["coverage"], metrics, {"planners": rows, "map_info": info},
                           [ctx.out_dir / "results.json", *pictures], row=row)

    def trial_label(self, params: dict[str, Any], cfg: DictConfig) -> str:
        return f"table1-{params['map']}"

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path,
                  rankings: list | None = None) -> list[Path]:
        trials = sorted(completed(study), key=lambda t: list(cfg.study.maps).index(t.params["map"])
                        if t.params["map"] in cfg.study.maps else 99)
        if not trials:
            return []
        head = ["map", "planner", "cleaned", "coverage", "steps", "distance m", "vs bound", "rotations",
                "paper distance m", "paper rotations"]
        rows, ratio = [], {}
        for t in trials:
            m, info = t.params["map"], t.user_attrs["map_info"]
            for planner, d in t.user_attrs["planners"].items():
                paper = PAPER_TABLE_I.get(planner) if m == PAPER_MAP else None
                bound = info["lower_bound_m"]
                rows.append([m, planner, f"{100 * d['cleaned_all']:.0f}%", f"{100 * d['coverage']:.1f}%", d["steps"],
                             d["distance_m"], f"{d['distance_m'] / bound:.2f}x" if bound else "-", d["rotations"],
                             f"{paper[1]:,.1f}" if paper else "", f"{paper[2]:,}" if paper else ""])
                ratio.setdefault(planner, []).append(d["distance_m"] / bound if bound else float("nan"))
        table = out_dir / "table1.md"
        table.write_text(markdown_table(head, rows) + "\nPaper: Table I, its own 20x20 room (Random / Zigzag / "
                         "ALL(PPO)); ours is the built-in living20. vs bound: distance over (free tiles - 1) x 0.5 m.\n")
        figure = bars_figure(ratio, out_dir / "table1_distance.png", "distance / lower bound, one dot a map",
                             "x lower bound", log=True)
        return [table, figure]
