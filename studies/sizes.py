"""``study=sizes``: full-grid PPO (``original``) against TL+DNUT (``all``) on empty square
rooms from 3x3 to 7x7 (Fig. 6). A grid.

Each trial trains one variant on one empty n x n room (start top-left facing east, like
``empty5x5``) for ``study.frames`` frames; solved: the greedy policy cleans it within
n*n + 1 steps (the optimum n*n - 1, plus 2, as 26 on 5x5). Objective: frames to solve as
a share of the budget (budget + 1 when never).

Figures: ``fig6_sizes.png`` (frames to solve against size, unsolved drawn at the top) and
``sizes.md`` (also the last sampled episode length and the policy's entropy).
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from pipeline.settings.errors import ConfigError  # noqa: E402
from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult, completed  # noqa: E402
from pipeline.settings.errors import listed  # noqa: E402
from pipeline.study.ranking import Ranking  # noqa: E402
from studies.figures import COLOURS, markdown_table  # noqa: E402
from components.tracking.schema import FRAMES_SHARE  # noqa: E402
from studies.runs import frames_ranking, frames_share, result_row, train_seed  # noqa: E402


def empty_room(n: int, folder: Path) -> Path:
    """An empty n x n room file (start top-left, facing east)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"empty{n}x{n}.txt"
    rows = [">" + "." * (n - 1)] + ["." * n] * (n - 1)
    path.write_text("\n".join(rows) + "\n")
    return path


class SizesStudy(StudyDefinition):
    """The sizes grid; see the module docstring."""

    objective_text = ("frames to solve / budget (budget + 1 when never) of one variant on one room and seed, "
                      "lower is better; the answer ranks the variants on each room by their median over the seeds")
    extends = ("variants", "sizes", "seeds")

    def check(self, cfg: DictConfig) -> None:
        listed(cfg.study.variants, "study.variants", str)
        listed(cfg.study.seeds, "study.seeds", int)
        sizes = listed(cfg.study.sizes, "study.sizes", int)
        if min(sizes) < 2:
            raise ConfigError(f"study.sizes: expected room sides of at least 2, got {sizes}")

    def grid(self, cfg: DictConfig) -> dict[str, list[Any]]:
        return {"variant": list(cfg.study.variants), "size": list(cfg.study.sizes), "seed": list(cfg.study.seeds)}

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        n, frames = int(ctx.params["size"]), int(ctx.cfg.study.frames)
        room = empty_room(n, ctx.out_dir)
        overrides = {"env": {"map": str(room)},
                     "train": {"frames": frames, "target_steps": n * n + 1, "eval_max_steps": 4 * n * n}}
        record = train_seed(ctx, overrides, int(ctx.params["seed"]), groups={"variant": str(ctx.params["variant"])})
        share = frames_share(record, frames)
        return TrialResult(share, {FRAMES_SHARE: share}, {"seed_record": record}, row=result_row([record], None))

    def rankings(self, study: optuna.Study, cfg: DictConfig) -> list[Ranking]:
        """On each room, largest first (the paper: the full grid fails from 7x7), frames to solve per variant."""
        trials = completed(study)
        out = []
        for n in sorted({t.params["size"] for t in trials}, reverse=True):
            groups: dict[str, list[optuna.trial.FrozenTrial]] = {}
            for t in sorted(trials, key=lambda t: t.params["seed"]):
                if t.params["size"] == n:
                    groups.setdefault(t.params["variant"], []).append(t)
            out.append(frames_ranking(groups, "variant", f"empty {n}x{n}", key=f"frames_to_solve_{n}x{n}"))
        return out

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path,
                  rankings: list[Ranking] | None = None) -> list[Path]:
        trials = completed(study)
        if not trials:
            return []
        rankings = rankings or self.rankings(study, cfg)
        frames = int(cfg.study.frames)
        fig, ax = plt.subplots(figsize=(6, 4))
        rows = []
        for i, v in enumerate(cfg.study.variants):
            ts = sorted((t for t in trials if t.params["variant"] == v), key=lambda t: (t.params["size"], t.params["seed"]))
            xs = [t.params["size"] for t in ts]
            ys = [t.user_attrs["seed_record"]["solved_at_frames"] for t in ts]
            ax.scatter(xs, [frames * 1.05 if y is None else y for y in ys], color=COLOURS[i], label=v,
                       marker="o", s=30)
            ax.scatter([x for x, y in zip(xs, ys) if y is None], [frames * 1.05] * sum(y is None for y in ys),
                       color=COLOURS[i], marker="x", s=60)
            for t in ts:
                r = t.user_attrs["seed_record"]
                rows.append([v, f"{t.params['size']}x{t.params['size']}", t.params["seed"],
                             "-" if r["solved_at_frames"] is None else f"{r['solved_at_frames']:,}",
                             r["last"].get("train/episode_steps", float("nan")), t.params["size"] ** 2 - 1,
                             r["last"].get("losses/entropy", float("nan"))])
        ax.axhline(frames, color="gray", ls=":", label=f"budget {frames:,} (x: never solved)")
        ax.set_xlabel("room side n (empty n x n)")
        ax.set_ylabel("frames until solved")
        ax.set_title("Fig. 6 (ours); paper: full grid fails from 7x7")
        fig.text(0.01, 0.01, textwrap.fill(f"{rankings[0].quantity}: {rankings[0].sentence}", 100), fontsize=7,
                 color="dimgray", va="bottom")
        ax.legend(fontsize=8)
        fig.tight_layout(rect=(0, 0.1, 1, 1))
        path = out_dir / "fig6_sizes.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        table = out_dir / "sizes.md"
        answers = "".join(f"## {r.title}\n\n{r.sentence}\n\n" + markdown_table(r.head, r.rows()) + "\n"
                          for r in rankings)
        table.write_text(answers + markdown_table(["variant", "room", "seed", "frames to solve", "last sampled steps",
                                                   "optimum", "entropy"], rows))
        return [path, table]
