"""The online planners against the full-map lane tour: the price of not knowing, and what a step costs.

Three kinds of JSON lines (``"bench": "online_planners"``, ``"part"`` says which):

- ``quality``: one line per suite, sensor radius and online planner, from a batched suite
  evaluation (``pipeline.evaluate.evaluate_suite(..., batched=True)``, every room in one
  env): rooms cleaned, collisions, capped episodes, the price of not knowing (the
  planner's cleaning time over the full-map ``lane_tour``'s in the same room: median, p90,
  mean, max and the worst rooms), the median T90/T99/T100 and the wall seconds of the
  suite's evaluation. The full-map ``lane_tour`` runs once per suite (the reference line,
  ``"planner": "lane_tour"``).
- ``step``: one line per online planner and radius: milliseconds a planner's call costs
  per env and step on 40x40 rooms (``--step-rooms`` generated rooms, one a row, played to
  the end), the mean and the slowest call; the env's own step is timed apart.
- ``summary``: one line per radius, the best planner by median price.

Usage::

    python benchmarks/planners/online_planners.py                      # test, styles, unknown; radius 1 and 4
    python benchmarks/planners/online_planners.py --suites dev --radii 4 --planners frontier,bastar
    python benchmarks/planners/online_planners.py --parts step
    python benchmarks/planners/online_planners.py --planners lane_replan --reference-cache /tmp/lane_tour_times.json

The machine is shared and noisy: the seconds are for comparing planners within one run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import numpy as np  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.generator import generate_room  # noqa: E402
from components.planners.online.bastar import BAStarPlanner  # noqa: E402
from components.planners.online.frontier import FrontierPlanner  # noqa: E402
from components.planners.online.lane_replan import ReplanningLaneTourPlanner  # noqa: E402
from components.planners.tours.lane_tour import LaneTourPlanner  # noqa: E402
from pipeline.evaluate.suite import default_env, evaluate_suite  # noqa: E402

ONLINE = {"frontier": FrontierPlanner, "bastar": BAStarPlanner, "lane_replan": ReplanningLaneTourPlanner}
REFERENCE = "lane_tour"


def _emit(line: dict) -> None:
    print(json.dumps(line), flush=True)


def _rows(doc: dict, name: str) -> dict[str, dict]:
    return {room["map"]: next(p for p in room["planners"] if p["planner"] == name) for room in doc["rooms"]}


def reference_times(suite: str, max_rooms: int | None, cache: Path | None = None) -> dict[str, float]:
    """The full-map lane tour's cleaning time on every room of ``suite`` (and its line).

    With ``cache`` (a JSON file of ``{suite: {room: seconds}}``) a suite found there is read
    back instead of planned again (the tour is deterministic; minutes on ``suite:test``), and
    one planned is added to it.
    """
    key = f"{suite}:{max_rooms}"
    stored = json.loads(cache.read_text()) if cache is not None and cache.exists() else {}
    if key in stored:
        _emit({"bench": "online_planners", "part": "quality", "suite": suite, "radius": "full", "planner": REFERENCE,
               "rooms": len(stored[key]), "cached": str(cache)})
        return stored[key]
    t0 = time.perf_counter()
    doc = evaluate_suite(suite, {REFERENCE: LaneTourPlanner()}, max_rooms=max_rooms, batched=True, progress=None)
    rows = _rows(doc, REFERENCE)
    _emit({"bench": "online_planners", "part": "quality", "suite": suite, "radius": "full", "planner": REFERENCE,
           "rooms": len(rows), "cleaned": sum(p["cleaned_all"] == 1 for p in rows.values()),
           "collisions": sum(p["collisions"] for p in rows.values()), "seconds": round(time.perf_counter() - t0, 1)})
    times = {m: float(p["cleaning_time_s"]) for m, p in rows.items()}
    if cache is not None:
        cache.write_text(json.dumps({**stored, key: times}))
    return times


def _median(values: list[float | None]) -> float | None:
    kept = [v for v in values if v is not None]
    return round(statistics.median(kept), 2) if kept else None


def quality(suite: str, radius: int, names: list[str], ref: dict[str, float], max_rooms: int | None) -> dict:
    """One line per planner on one suite at one radius; returns each planner's median price."""
    env = dataclasses.replace(default_env(), sensor_radius=radius)
    medians = {}
    for name in names:
        t0 = time.perf_counter()
        doc = evaluate_suite(suite, {name: ONLINE[name]()}, env=env, max_rooms=max_rooms, batched=True, progress=None)
        seconds = time.perf_counter() - t0
        rows = _rows(doc, name)
        price = {m: float(p["cleaning_time_s"]) / ref[m] for m, p in rows.items()}
        values = list(price.values())
        worst = sorted(price, key=price.get, reverse=True)[:3]
        medians[name] = statistics.median(values)
        _emit({"bench": "online_planners", "part": "quality", "suite": suite, "radius": radius, "planner": name,
               "rooms": len(rows), "cleaned": sum(p["cleaned_all"] == 1 for p in rows.values()),
               "collisions": sum(p["collisions"] for p in rows.values()),
               "capped": sum(p["capped"] for p in rows.values()),
               "price_median": round(medians[name], 4), "price_p90": round(float(np.percentile(values, 90)), 4),
               "price_mean": round(float(np.mean(values)), 4), "price_max": round(max(values), 4),
               "worst": {m: round(price[m], 3) for m in worst},
               "t90_s_median": _median([p["t90_s"] for p in rows.values()]),
               "t99_s_median": _median([p["t99_s"] for p in rows.values()]),
               "t100_s_median": _median([p["t100_s"] for p in rows.values()]),
               "seconds": round(seconds, 1)})
    return medians


def step_cost(radius: int, names: list[str], rooms: int, seed: int) -> None:
    """Milliseconds a planner call costs per env and step on ``rooms`` generated 40x40 rooms."""
    maps = [generate_room(np.random.default_rng(seed + i), height=40, width=40, partitions=(2, 5),
                          furniture_density=0.1, name=f"gen40-{seed + i}") for i in range(rooms)]
    for name in names:
        env = CleaningEnv(maps, len(maps), max_steps=50 * max(m.reachable_tiles for m in maps), sensor_radius=radius)
        planner = ONLINE[name]()
        planner(env.reset())  # compile the kernels outside the timing
        td, calls, env_s, steps = env.reset(), [], 0.0, 0
        planner.reset()
        while not bool(td["done"].all()):
            alive = int((~td["done"]).sum())
            t0 = time.perf_counter()
            td = planner(td)
            calls.append((time.perf_counter() - t0) / alive)
            t1 = time.perf_counter()
            td = env.step(td).pop("next")
            env_s += time.perf_counter() - t1
            steps += 1
        _emit({"bench": "online_planners", "part": "step", "planner": name, "radius": radius, "room": "40x40",
               "rooms": rooms, "steps": steps, "ms_per_env_step": round(1000 * float(np.mean(calls)), 4),
               "ms_per_env_step_p99": round(1000 * float(np.percentile(calls, 99)), 4),
               "ms_per_env_step_max": round(1000 * max(calls), 4),
               "env_ms_per_step": round(1000 * env_s / steps, 4), "plans_made": planner.plans_made})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suites", default="test,styles,unknown")
    parser.add_argument("--radii", default="1,4")
    parser.add_argument("--planners", default=",".join(ONLINE))
    parser.add_argument("--parts", default="quality,step")
    parser.add_argument("--max-rooms", type=int, default=None)
    parser.add_argument("--step-rooms", type=int, default=4)
    parser.add_argument("--seed", type=int, default=4040)
    parser.add_argument("--reference-cache", type=Path, default=None,
                        help="JSON file keeping the full-map lane tour's times per suite between runs")
    args = parser.parse_args()
    names = [n for n in args.planners.split(",") if n]
    unknown = [n for n in names if n not in ONLINE]
    if unknown:
        parser.error(f"--planners: expected names from {sorted(ONLINE)}, got {unknown}")
    radii = [int(r) for r in args.radii.split(",")]
    parts = set(args.parts.split(","))
    if "step" in parts:
        for radius in radii:
            step_cost(radius, names, args.step_rooms, args.seed)
    if "quality" in parts:
        best: dict[int, dict[str, list[float]]] = {r: {n: [] for n in names} for r in radii}
        for suite in args.suites.split(","):
            ref = reference_times(suite, args.max_rooms, args.reference_cache)
            for radius in radii:
                for name, med in quality(suite, radius, names, ref, args.max_rooms).items():
                    best[radius][name].append(med)
        for radius in radii:
            _emit({"bench": "online_planners", "part": "summary", "radius": radius,
                   "median_price_by_suite": {n: [round(v, 4) for v in vals] for n, vals in best[radius].items()},
                   "best": min(best[radius], key=lambda n: max(best[radius][n]))})


if __name__ == "__main__":
    main()
