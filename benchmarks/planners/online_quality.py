"""How well learned policies clean rooms they have never seen *and do not know*: issue 27's targets.

For each sensor radius, every policy (training checkpoints, shipped policies) and every
online planner acts by argmax on every room of a suite with the range sensor on (each
room's own start). Cleaning time is what a robot pays (``eval.speed_mps``, ``eval.turn_s``).
Prints JSON lines:

- one line per policy and planner and radius: rooms cleaned, capped, collisions, the median
  cleaning time, its median over the best online planner's on the same room
  (``time_vs_best_online_median``; the best is the online planner with the lowest median
  time over the rooms) and the price of not knowing (``price_median``: cleaning time over
  the full-map reference planner's, ``lane_tour`` by default, per room, median);
- with several checkpoints, a ``median`` line over them (and their spread, min and max);
- with ``--clones`` (the starting policies of the checkpoints' RL stage, in the same
  order), one ``rl_stage`` line per pair: medians over rooms of the RL policy's cleaning
  time over its clone's, and the issue's target (at least 5% less);
- one ``inference`` line per radius: greedy steps/s of the first policy at 4096 envs.

The full-map reference is planned once per suite and kept in ``--reference-cache`` (it does
not depend on the radius); with ``--online-cache`` the online planners' per-room results are
kept too, per suite and radius (they do not change between runs of policies).

Usage::

    python benchmarks/planners/online_quality.py --suite dev --radius 1 4 --checkpoints a.pt b.pt c.pt
    python benchmarks/planners/online_quality.py --suite test --checkpoints rl0.pt rl1.pt rl2.pt \\
        --clones bc0.pt bc1.pt bc2.pt --online known_greedy frontier
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from torchrl.envs.utils import ExplorationType, set_exploration_type  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.suites import suite_rooms  # noqa: E402
from components.planners.base import PlannerContext  # noqa: E402
from components.planners.policy import PolicyPlanner  # noqa: E402
from pipeline.evaluate.suite import default_env, evaluate_suite  # noqa: E402

TIME = "cleaning_time_s"


def registry_planners(names: list[str]) -> dict[str, object]:
    """The planners ``names`` of ``pipeline/conf/planners/registry.yaml`` (full-map or online)."""
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[2] / "pipeline" / "conf"),
                               version_base=None):
        cfg = compose("config")
    return {n: instantiate(cfg.planners[n], _partial_=True)(PlannerContext()) for n in names}


def per_room(doc: dict, key: str = TIME) -> dict[str, dict[str, dict]]:
    """``{planner: {room: entry}}`` of a suite document."""
    table: dict[str, dict[str, dict]] = {}
    for room in doc["rooms"]:
        for p in room["planners"]:
            table.setdefault(p["planner"], {})[room["map"]] = p
    return table


def median_ratio(mine: dict[str, dict], ref: dict[str, float], *, both: bool = True) -> float | None:
    """Median over rooms (cleaned by ``mine`` when ``both``) of ``mine``'s time over ``ref``'s."""
    ratios = [e[TIME] / ref[room] for room, e in mine.items()
              if room in ref and ref[room] > 0 and (not both or e["cleaned_all"] == 1)]
    return statistics.median(ratios) if ratios else None


def reference_times(suite: str, planner: str, max_rooms: int | None, cache: Path | None) -> dict[str, float]:
    """The full-map ``planner``'s cleaning time per room (read from ``cache`` when it holds them)."""
    key = f"{suite}:{planner}:{max_rooms}"
    stored = json.loads(cache.read_text()) if cache is not None and cache.exists() else {}
    if key not in stored:
        doc = evaluate_suite(suite, registry_planners([planner]), max_rooms=max_rooms, progress=None, batched=True)
        stored[key] = {room: e[TIME] for room, e in per_room(doc)[planner].items() if e["cleaned_all"] == 1}
        if cache is not None:
            cache.parent.mkdir(parents=True, exist_ok=True)
            cache.write_text(json.dumps(stored))
    return stored[key]


KEPT = (TIME, "cleaned_all", "capped", "collisions")


def played(suite: str, radius: int | None, planners: dict[str, object], max_rooms: int | None,
           cache: Path | None, cached: set[str]) -> dict[str, dict[str, dict]]:
    """``{planner: {room: entry}}`` at ``radius``; the planners named in ``cached`` are read from
    ``cache`` when it holds them (and stored there once played): online planners do not change
    between runs, and some are slow (``lane_replan``)."""
    stored = json.loads(cache.read_text()) if cache is not None and cache.exists() else {}
    def key(name: str) -> str:
        return f"{suite}:{radius}:{max_rooms}:{name}"

    table = {n: stored[key(n)] for n in planners if n in cached and key(n) in stored}
    todo = {n: p for n, p in planners.items() if n not in table}
    if todo:
        env = replace(default_env(), sensor_radius=radius)
        doc = evaluate_suite(suite, todo, env=env, max_rooms=max_rooms, progress=None, batched=True)
        table.update({n: {r: {k: e[k] for k in KEPT} for r, e in rooms.items()} for n, rooms in per_room(doc).items()})
    if cache is not None and any(n in cached and key(n) not in stored for n in table):
        stored.update({key(n): table[n] for n in table if n in cached})
        cache.parent.mkdir(parents=True, exist_ok=True)
        cache.write_text(json.dumps(stored))
    return {n: table[n] for n in planners}


def radius_lines(suite: str, radius: int | None, policies: dict[str, object], online: dict[str, object],
                 ref: dict[str, float], max_rooms: int | None, pairs: list[tuple[str, str]],
                 online_cache: Path | None = None) -> list[dict]:
    """One line per policy and online planner at ``radius``, then the RL/clone pairs."""
    t0 = time.perf_counter()
    table = played(suite, radius, {**policies, **online}, max_rooms, online_cache, set(online))
    seconds = time.perf_counter() - t0
    medians = {n: statistics.median(e[TIME] for e in table[n].values()) for n in online}
    best = min(medians, key=medians.get) if medians else None
    best_times = {r: e[TIME] for r, e in table[best].items()} if best else {}
    lines = []
    for name, rooms in table.items():
        entries = list(rooms.values())
        lines.append({"bench": "online_quality", "suite": suite, "radius": radius or "full", "planner": name,
                      "kind": "online" if name in online else "policy", "rooms": len(entries),
                      "cleaned": sum(e["cleaned_all"] == 1 for e in entries),
                      "capped": sum(int(e["capped"]) for e in entries),
                      "collisions": sum(e["collisions"] for e in entries),
                      "time_median_s": statistics.median(e[TIME] for e in entries),
                      "best_online": best, "time_vs_best_online_median": median_ratio(rooms, best_times),
                      "price_median": median_ratio(rooms, ref)})
    for name, clone in pairs:
        ratio = median_ratio(table[name], {r: e[TIME] for r, e in table[clone].items()})
        lines.append({"bench": "online_quality", "suite": suite, "radius": radius or "full", "rl_stage": name,
                      "clone": clone, "time_vs_clone_median": ratio,
                      "target_time_vs_clone<=0.95": ratio is not None and ratio <= 0.95})
    lines.append({"bench": "online_quality", "suite": suite, "radius": radius or "full", "suite_seconds": round(seconds, 1)})
    return lines


def median_line(lines: list[dict], prefix: str) -> dict | None:
    """The median, min and max over the checkpoint lines (``prefix`` names) of each figure."""
    mine = [ln for ln in lines if ln.get("planner", "").startswith(prefix)]
    if len(mine) < 2:
        return None
    out = {"bench": "online_quality", "suite": mine[0]["suite"], "radius": mine[0]["radius"],
           "planner": f"median of {len(mine)} {prefix}"}
    for key in ("cleaned", "capped", "collisions", "time_median_s", "time_vs_best_online_median", "price_median"):
        values = [ln[key] for ln in mine if ln[key] is not None]
        if values:
            out[key] = statistics.median(values)
            out[f"{key}_range"] = [min(values), max(values)]
    return out


def inference(policy: PolicyPlanner, radius: int | None, n_envs: int = 4096, steps: int = 50) -> dict:
    """Greedy steps per second of ``policy`` on ``n_envs`` rows of suite rooms with the sensor on."""
    rooms = [r for r in suite_rooms("test") if max(r.height, r.width) <= 32]
    env = policy.wrap_env(CleaningEnv(rooms, n_envs, max_steps=10_000, seed=0, sensor_radius=radius))
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.step_and_maybe_reset(policy(td))[1]  # warm-up: kernels compiled
        t0 = time.perf_counter()
        for _ in range(steps):
            td = env.step_and_maybe_reset(policy(td))[1]
        seconds = time.perf_counter() - t0
    return {"bench": "online_quality", "radius": radius or "full", "inference_n_envs": n_envs,
            "steps_per_s": round(n_envs * steps / seconds, 1), "torch_threads": torch.get_num_threads()}


def _radius(text: str) -> int | None:
    return None if text == "full" else int(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="dev")
    parser.add_argument("--radius", nargs="+", type=_radius, default=[1, 4])
    parser.add_argument("--checkpoints", nargs="*", default=[])
    parser.add_argument("--clones", nargs="*", default=[], help="the RL stage's starting policies, same order")
    parser.add_argument("--shipped", nargs="*", default=[], help="shipped policy names")
    parser.add_argument("--online", nargs="*", default=["known_greedy"], help="online planners of the registry")
    parser.add_argument("--reference", default="lane_tour", help="the full-map planner of the price of not knowing")
    parser.add_argument("--reference-cache", type=Path, default=Path("/tmp/online_quality_reference.json"))
    parser.add_argument("--online-cache", type=Path, default=None,
                        help="a JSON file keeping the online planners' per-room results between runs")
    parser.add_argument("--max-rooms", type=int, default=None)
    parser.add_argument("--no-inference", action="store_true")
    args = parser.parse_args()
    if args.clones and len(args.clones) != len(args.checkpoints):
        parser.exit(2, f"online_quality: expected one clone per checkpoint, got {len(args.clones)} for "
                       f"{len(args.checkpoints)}\n")
    policies: dict[str, object] = {f"shipped:{n}": PolicyPlanner.from_shipped(PlannerContext(), n) for n in args.shipped}
    pairs = []
    for i, path in enumerate(args.checkpoints):
        policies[f"ckpt{i}"] = PolicyPlanner.from_checkpoint(path)
        if args.clones:
            pairs.append((f"ckpt{i}", f"clone{i}"))
            policies[f"clone{i}"] = PolicyPlanner.from_checkpoint(args.clones[i])
    ref = reference_times(args.suite, args.reference, args.max_rooms, args.reference_cache)
    print(json.dumps({"bench": "online_quality", "suite": args.suite, "reference": args.reference,
                      "reference_rooms": len(ref), "reference_time_median_s": statistics.median(ref.values())}),
          flush=True)
    for radius in args.radius:
        online = registry_planners(args.online)
        lines = radius_lines(args.suite, radius, policies, online, ref, args.max_rooms, pairs, args.online_cache)
        for prefix in ("ckpt", "clone"):
            if (line := median_line(lines, prefix)) is not None:
                lines.append(line)
        for line in lines:
            print(json.dumps(line), flush=True)
        if policies and not args.no_inference:
            print(json.dumps(inference(next(iter(policies.values())), radius)), flush=True)


if __name__ == "__main__":
    main()
