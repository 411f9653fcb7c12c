"""Pictures and tables the studies share: learning curves, bars, side-by-side paths, markdown."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

COLOURS = plt.rcParams["axes.prop_cycle"].by_key()["color"]


def draw_curves(ax, curves: Mapping[str, Sequence[Sequence[Sequence[float]]]],
                ylabel: str = "steps per episode (sampled)") -> None:
    """One colour per label, one thin line per seed's ``[[frames, value], ...]`` curve, on ``ax``."""
    for i, (label, seeds) in enumerate(curves.items()):
        for k, curve in enumerate(seeds):
            if curve:
                x, y = zip(*[(c[0], c[1]) for c in curve])
                ax.plot(x, y, color=COLOURS[i % len(COLOURS)], alpha=0.8, lw=1.2, label=label if k == 0 else None)
    ax.set_xlabel("frames")
    ax.set_ylabel(ylabel)
    ax.legend()


def curves_figure(curves: Mapping[str, Sequence[Sequence[Sequence[float]]]], path: Path, title: str,
                  ylabel: str = "steps per episode (sampled)", note: str | None = None) -> Path:
    """:func:`draw_curves` as a figure of its own."""
    fig, ax = plt.subplots(figsize=(7, 4))
    draw_curves(ax, curves, ylabel)
    ax.set_title(title)
    if note:
        fig.text(0.01, 0.01, note, fontsize=8, color="dimgray")
    fig.tight_layout(rect=(0, 0.04 if note else 0, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def bars_figure(values: Mapping[str, Sequence[float]], path: Path, title: str, ylabel: str,
                paper: Mapping[str, float] | None = None, log: bool = False) -> Path:
    """Mean bar per label with every seed's value as a dot; the paper's values as red marks.

    A label without a value is written "not run" in its slot (an empty slot would read as 0).
    """
    labels = list(values)
    fig, ax = plt.subplots(figsize=(7, 4))
    for i, label in enumerate(labels):
        v = [x for x in values[label] if x == x]
        if not v:
            ax.text(i, 0.5, "not run", transform=ax.get_xaxis_transform(), ha="center", va="center",
                    rotation=90, color="dimgray", fontsize=10)
            continue
        ax.bar(i, np.mean(v), color=COLOURS[i % len(COLOURS)], alpha=0.7)
        ax.scatter([i] * len(v), v, color="black", s=12, zorder=3)
        if paper and label in paper:
            ax.scatter([i], [paper[label]], marker="_", s=600, color="tab:red", zorder=4,
                       label="paper" if i == labels.index(next(k for k in labels if k in paper)) else None)
    ax.set_xticks(range(len(labels)), labels)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if log:
        ax.set_yscale("log")
    if paper and any(label in paper for label in labels):
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def side_by_side(pictures: Mapping[str, Path], path: Path, title: str) -> Path:
    """PNG pictures (e.g. ``render_path_png``'s) in one row, each under its label."""
    # At least 6 inches wide, so the title of a single picture is not cut off.
    fig, axes = plt.subplots(1, len(pictures), figsize=(max(3.2 * len(pictures), 6.0), 3.6), squeeze=False)
    for ax, (label, picture) in zip(axes[0], pictures.items()):
        ax.imshow(plt.imread(picture))
        ax.set_title(label, fontsize=10)
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def markdown_table(head: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    def cell(v: object) -> str:
        if isinstance(v, float):
            return "-" if v != v else f"{v:,.0f}" if abs(v) >= 1000 else f"{v:.3g}"
        return str(v)
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def render_paths(map_spec: str, paths: Mapping[str, Sequence[Sequence[int]]], path: Path, title: str) -> Path:
    """Each labelled path drawn on the map (``render_path_png``), then all in one row."""
    from components.env.maps.loader import load_map
    from components.env.viewer_image import render_path_png

    gmap = load_map(map_spec)
    folder = path.parent / f"{path.stem}_parts"
    folder.mkdir(parents=True, exist_ok=True)
    pictures = {label: render_path_png(gmap, [tuple(s) for s in states], folder / f"{label}.png", title=label)
                for label, states in paths.items()}
    return side_by_side(pictures, path, title)
