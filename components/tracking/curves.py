"""A training run's learning curves as one PNG, drawn from its stored metric history.

Read back from the store (not kept in memory), so a resumed run's picture holds the
whole run. Panels: greedy-check steps and coverage, training episode length and return
against frames, and the paper's Fig. 9 (steps per episode against episodes).
"""

from __future__ import annotations

from pathlib import Path

from mlflow.tracking import MlflowClient

from components.tracking.schema import FIG9_STEPS

PANELS = (
    ("greedy/steps", "greedy check: steps", "frames"),
    ("greedy/coverage", "greedy check: coverage", "frames"),
    ("train/episode_steps", "training episodes: mean steps", "frames"),
    (FIG9_STEPS, "Fig. 9: steps per episode", "episodes"),
)


def history(client: MlflowClient, run_id: str, key: str) -> tuple[list[int], list[float]]:
    """``(steps, values)`` of a metric, by step."""
    points = sorted(client.get_metric_history(run_id, key), key=lambda m: m.step)
    return [m.step for m in points], [m.value for m in points]


def learning_curves_png(client: MlflowClient, run_id: str, path: str | Path, title: str = "") -> Path | None:
    """Draw the run's curves into ``path``; ``None`` when it logged none of them."""
    series = {key: history(client, run_id, key) for key, _, _ in PANELS}
    if not any(xs for xs, _ in series.values()):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9, 6))
    for ax, (key, label, x_label) in zip(axes.flat, PANELS):
        xs, ys = series[key]
        ax.plot(xs, ys, color="#2e6bd1", lw=1.2, marker="." if len(xs) < 30 else None)
        ax.set_title(f"{label} ({key})", fontsize=9)
        ax.set_xlabel(x_label)
        ax.grid(alpha=0.3)
        if not xs:
            # greedy/steps is logged only by a check that cleaned the map (a capped length is no result).
            why = "no check cleaned the map" if key == "greedy/steps" else "not logged"
            ax.text(0.5, 0.5, why, ha="center", va="center", transform=ax.transAxes, color="grey")
    fig.suptitle(title or run_id, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
