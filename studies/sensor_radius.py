"""``study=sensor_radius``: the price of not knowing against the sensor's range (issue 27).

A grid over ``study.radii`` (tiles, or ``full``: the whole map), ``study.planners`` (online
planners and learned policies of the registry) and ``study.seeds``. Each trial plays one
planner on the first ``study.max_rooms`` rooms of ``study.suite``, argmax, from a random
start tile and heading drawn by the seed, with ``env.sensor.radius`` set to the trial's
radius. Its price of not knowing is, per room, its cleaning time over the full-map
``study.reference`` planner's (``lane_tour``) from the same start; the trial's objective is
the median over the rooms.

At ``full`` a policy trained for unknown rooms cannot read the full map (its known-map
inputs have an unknown channel): ``study.full_map`` names the full-map counterpart that
stands in for it there (the online cleaner's: the shipped full-map ``cleaner``).

Figures: ``sensor_radius.png`` (the price against the radius, one line a planner, the
spread of the seeds as a band) and ``sensor_radius.md``.
"""

from __future__ import annotations

import json
import statistics
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import optuna  # noqa: E402
from omegaconf import DictConfig  # noqa: E402

from pipeline.evaluate import evaluate_suite  # noqa: E402
from pipeline.settings.errors import ConfigError, listed  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402
from pipeline.study.definition import StudyDefinition, TrialContext, TrialResult, completed  # noqa: E402
from studies.figures import COLOURS, markdown_table  # noqa: E402

TIME = "cleaning_time_s"
FULL = "full"


def radius_value(radius: Any) -> int | None:
    """``full`` as None (no sensor), else the radius in tiles."""
    return None if str(radius) == FULL else int(radius)


def _times(doc: dict, name: str) -> dict[str, dict]:
    return {room["map"]: next(p for p in room["planners"] if p["planner"] == name) for room in doc["rooms"]}


class SensorRadiusStudy(StudyDefinition):
    """The radius x planner x seed grid; see the module docstring."""

    objective_text = "median over rooms of cleaning time / full-map reference's, lower is better"

    def check(self, cfg: DictConfig) -> None:
        s = cfg.study
        radii = listed(s.radii, "study.radii", (int, str))
        bad = [r for r in radii if not (str(r) == FULL or (isinstance(r, int) and r >= 1))]
        if bad:
            raise ConfigError(f"study.radii: expected radii >= 1 or 'full', got {bad}")
        listed(s.planners, "study.planners", str)
        listed(s.seeds, "study.seeds", int)
        if s.max_rooms is not None and (not isinstance(s.max_rooms, int) or s.max_rooms < 1):
            raise ConfigError(f"study.max_rooms: expected a positive integer or null, got {s.max_rooms!r}")

    def grid(self, cfg: DictConfig) -> dict[str, list[Any]]:
        s = cfg.study
        return {"radius": [str(r) for r in s.radii], "planner": list(s.planners), "seed": list(s.seeds)}

    def reference(self, ctx: TrialContext, settings: Any, seed: int) -> dict[str, float]:
        """The full-map reference's cleaning time per room from the seed's starts (cached in the study folder)."""
        s = ctx.cfg.study
        cache = ctx.out_dir.parent / "reference.json"
        key = f"{s.suite}:{s.reference}:{s.max_rooms}:{seed}"
        stored = json.loads(cache.read_text()) if cache.is_file() else {}
        if key not in stored:
            planners = settings.planners.build([str(s.reference)])
            env = replace(settings.env.with_start("random"), sensor_radius=None)
            doc = evaluate_suite(str(s.suite), planners, env=env, max_rooms=s.max_rooms, seed=seed,
                                 progress=None, batched=True, time_model=settings.eval.time)
            stored[key] = {m: e[TIME] for m, e in _times(doc, str(s.reference)).items() if e["cleaned_all"] == 1}
            cache.write_text(json.dumps(stored))
        return stored[key]

    def run_trial(self, ctx: TrialContext) -> TrialResult:
        s = ctx.cfg.study
        radius, seed = radius_value(ctx.params["radius"]), int(ctx.params["seed"])
        name = str(ctx.params["planner"])
        acting = str(s.full_map.get(name, name)) if radius is None else name
        settings = load_settings(ctx.cfg, study=False)
        ref = self.reference(ctx, settings, seed)
        env = replace(settings.env.with_start("random"), sensor_radius=radius)
        doc = evaluate_suite(str(s.suite), settings.planners.build([acting]), env=env, max_rooms=s.max_rooms,
                             seed=seed, progress=None, batched=True, time_model=settings.eval.time,
                             out_dir=ctx.out_dir)
        rooms = _times(doc, acting)
        prices = [e[TIME] / ref[m] for m, e in rooms.items() if m in ref and e["cleaned_all"] == 1]
        price = statistics.median(prices) if prices else float("inf")
        metrics = {"sensor/price_median": price,
                   "sensor/time_median_s": statistics.median(e[TIME] for e in rooms.values()),
                   "sensor/rooms_cleaned_share": sum(e["cleaned_all"] == 1 for e in rooms.values()) / len(rooms),
                   "sensor/collisions": float(sum(e["collisions"] for e in rooms.values())),
                   "sensor/capped": float(sum(int(e["capped"]) for e in rooms.values()))}
        row = {"radius": str(ctx.params["radius"]), "planner": name, "acting": acting, "seed": seed,
               "price_median": price}
        return TrialResult(price, metrics, {"metrics": metrics, "row": row}, [ctx.out_dir / "results.json"], row=row)

    def trial_label(self, params: dict[str, Any], cfg: DictConfig) -> str:
        return f"sensor_radius-r{params['radius']}-{params['planner']}-s{params['seed']}"

    def summarize(self, study: optuna.Study, cfg: DictConfig, out_dir: Path) -> list[Path]:
        trials = completed(study)
        if not trials:
            return []
        radii = [str(r) for r in cfg.study.radii]
        prices: dict[str, dict[str, list[float]]] = {}
        for t in trials:
            prices.setdefault(t.params["planner"], {}).setdefault(t.params["radius"], []).append(t.value)
        return [price_figure(prices, radii, out_dir / "sensor_radius.png"),
                price_table(prices, radii, out_dir / "sensor_radius.md")]


def price_figure(prices: dict[str, dict[str, list[float]]], radii: list[str], path: Path) -> Path:
    """The median price against the radius, one line a planner, min to max over the seeds as a band."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    xs = list(range(len(radii)))
    for i, (planner, by_radius) in enumerate(prices.items()):
        pts = [(x, by_radius[r]) for x, r in zip(xs, radii) if by_radius.get(r)]
        if not pts:
            continue
        x = [p[0] for p in pts]
        ax.plot(x, [statistics.median(v) for _, v in pts], "o-", color=COLOURS[i % len(COLOURS)], label=planner)
        ax.fill_between(x, [min(v) for _, v in pts], [max(v) for _, v in pts], color=COLOURS[i % len(COLOURS)],
                        alpha=0.2)
    ax.axhline(1.0, color="gray", ls=":", lw=1)
    ax.set_xticks(xs, radii)
    ax.set_xlabel("sensor radius (tiles; full: the whole map)")
    ax.set_ylabel("cleaning time / full-map lane_tour's (median)")
    ax.set_title("The price of not knowing")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def price_table(prices: dict[str, dict[str, list[float]]], radii: list[str], path: Path) -> Path:
    """Median (min-max over the seeds) of the price, a row a planner, a column a radius."""
    rows = [[planner, *(f"{statistics.median(v):.3f} ({min(v):.3f}-{max(v):.3f})" if (v := by.get(r)) else "-"
                        for r in radii)] for planner, by in prices.items()]
    path.write_text(markdown_table(["planner", *[f"r={r}" for r in radii]], rows)
                    + "\nPrice of not knowing: cleaning time over full-map lane_tour's from the same start, "
                      "median over the rooms; in brackets the range over the seeds.\n")
    return path
