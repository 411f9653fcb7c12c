"""A study's answer as a picture: each ranked thing's seeds, its median (or mean) and range, the verdict.

Drawn from a :class:`~pipeline.study.ranking.Ranking`, in its order, so the figure says what
the parent run's description and the printed summary say: a bar is the ranking's statistic,
the black line its range over the seeds, each dot a seed; a seed that never got there
(``inf``: never solved) is a cross at the top, marked "never". The verdict sentence is the
caption.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pipeline.study.ranking import Ranking  # noqa: E402
from studies.figures import COLOURS, draw_curves  # noqa: E402


def draw_ranking(ax, ranking: Ranking, ylabel: str, paper: Mapping[str, float] | None = None) -> None:
    """The ranking on ``ax``: one slot an entry (best left), the things not ranked at the right, "not run"."""
    finite = [v for e in ranking.entries for v in e.values if math.isfinite(v)] + list((paper or {}).values())
    top = max(finite, default=1.0) * 1.15 or 1.0
    names = [e.name for e in ranking.entries] + [name for name, _ in ranking.apart]
    for i, e in enumerate(ranking.entries):
        colour = COLOURS[i % len(COLOURS)]
        seeds = [v for v in e.values if math.isfinite(v)]
        if math.isfinite(e.centre):
            ax.bar(i, e.centre, color=colour, alpha=0.6)
        ax.plot([i, i], [min(e.low, top), min(e.high, top)], color="black", lw=1.5, zorder=3)
        ax.scatter([i] * len(seeds), seeds, color="black", s=14, zorder=4)
        for v in e.values:
            if math.isinf(v):
                ax.scatter([i], [top], marker="x", color="tab:red", s=50, zorder=5)
                ax.annotate("never", (i, top), textcoords="offset points", xytext=(0, 5), ha="center", fontsize=7)
        if paper and e.name in paper:
            ax.scatter([i], [paper[e.name]], marker="_", s=600, color="tab:red", zorder=6, label="paper")
    for j, (name, _) in enumerate(ranking.apart, len(ranking.entries)):
        ax.text(j, 0.5, "not run", transform=ax.get_xaxis_transform(), ha="center", va="center", rotation=90,
                color="dimgray", fontsize=10)
    places = [f"{'=' if e.tied else ''}{e.place}. {e.name}" for e in ranking.entries]
    ax.set_xticks(range(len(names)), places + [n for n, _ in ranking.apart],
                  rotation=20 if len(names) > 4 else 0)
    ax.set_xlim(-0.6, max(len(names) - 0.4, 0.6))
    ax.set_ylim(0, top * 1.08)
    ax.set_ylabel(f"{ylabel} ({ranking.statistic}, range, seeds)")
    if paper and any(e.name in paper for e in ranking.entries):
        ax.legend(fontsize=8)


def ranking_figure(ranking: Ranking, path: Path, title: str, ylabel: str,
                   curves: Mapping[str, Sequence[Sequence[Sequence[float]]]] | None = None,
                   paper: Mapping[str, float] | None = None, note: str | None = None) -> Path:
    """The ranking (with the learning curves beside it, when given) and its verdict as the caption."""
    panels = 2 if curves else 1
    fig, axes = plt.subplots(1, panels, figsize=(6.5 * panels, 4.4), squeeze=False)
    if curves:
        draw_curves(axes[0][0], curves)
        axes[0][0].set_title("steps per episode while training")
    draw_ranking(axes[0][-1], ranking, ylabel, paper)
    axes[0][-1].set_title(ranking.title, fontsize=9)
    fig.suptitle(title)
    caption = textwrap.fill(ranking.sentence, 110 * panels // 2 + 40) + (f"\n{note}" if note else "")
    fig.text(0.01, 0.01, caption, fontsize=8, color="dimgray", va="bottom")
    lines = caption.count("\n") + 1
    fig.tight_layout(rect=(0, 0.035 * lines + 0.01, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
