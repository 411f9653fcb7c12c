"""A picture of a suite evaluation: each planner's spread of ratios over the rooms.

One panel per ratio (distance / lower bound, distance / Zigzag, rotations / Zigzag,
distance / best classical); in each, a box per planner (median line, box from the 25th
to the 75th percentile, whiskers to the 10th and 90th) over one dot a room, red where
the planner left the room dirty.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from components.evaluation.reports.aggregate import RATIOS, room_ratios

SUITE_PNG = "suite.png"
_TITLES = {"distance_vs_bound": "distance / lower bound", "distance_vs_zigzag": "distance / Zigzag",
           "rotations_vs_zigzag": "rotations / Zigzag", "distance_vs_best_classical": "distance / best classical",
           "cleaning_time_vs_zigzag": "cleaning time / Zigzag",
           "cleaning_time_vs_lane_tour": "cleaning time / lane tour"}


def _points(rooms: Sequence[Mapping[str, object]], names: Sequence[str],
            ratio: str) -> dict[str, list[tuple[float, bool]]]:
    """planner -> (ratio, cleaned) per room where the ratio exists."""
    out: dict[str, list[tuple[float, bool]]] = {n: [] for n in names}
    for room in rooms:
        ratios = room_ratios(room)
        for p in room["planners"]:  # type: ignore[union-attr]
            value = ratios[str(p["planner"])][ratio]
            if value is not None and p["planner"] in out:
                out[str(p["planner"])].append((value, p["cleaned_all"] == 1))
    return out


def render_suite_png(doc: Mapping[str, object], path: str | Path) -> Path:
    """Write the suite's ratio picture to ``path``; returns it.

    Args:
        doc: a suite ``results.json`` document (``suite``, ``planners``, ``rooms``).
        path: the PNG file (folders created).
    """
    from components.env import viewer_image  # noqa: F401  (sets matplotlib's file-only backend)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter

    names: list[str] = list(doc["planners"])  # type: ignore[call-overload]
    rooms: Sequence[Mapping[str, object]] = doc["rooms"]  # type: ignore[assignment]
    fig, axes = plt.subplots(1, len(RATIOS), figsize=(3.2 * len(RATIOS) + 0.4 * len(names), 3.8), squeeze=False)
    for ax, ratio in zip(axes[0], RATIOS):
        points = _points(rooms, names, ratio)
        shown = [n for n in names if points[n]]
        for x, name in enumerate(shown, 1):
            values = [v for v, _ in points[name]]
            ax.boxplot([values], positions=[x], widths=0.5, whis=(10, 90), showfliers=False)
            offsets = [x + 0.18 * ((i % 7) - 3) / 3 for i in range(len(values))]
            ax.scatter(offsets, values, s=6, alpha=0.5, c=["tab:blue" if ok else "tab:red" for _, ok in points[name]],
                       marker="o", linewidths=0)
        if max((v for n in shown for v, _ in points[n]), default=1.0) > 3:
            ax.set_yscale("log")  # a random walk's 10x must not squash the planners near 1x
            ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:g}"[0] in "1235" else ""))
        ax.set_xticks(range(1, len(shown) + 1), shown, rotation=30, ha="right")
        ax.axhline(1.0, color="grey", lw=0.6, ls="--")
        ax.set_title(_TITLES[ratio], fontsize=10)
        if not shown:
            ax.text(0.5, 0.5, "no reference planner ran", ha="center", va="center", transform=ax.transAxes)
    fig.suptitle(f"suite:{doc['suite']}: {len(rooms)} rooms (red: room left dirty)", fontsize=11)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
