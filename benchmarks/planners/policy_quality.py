"""How well a learned cleaner cleans rooms it has never seen: the issue's targets, as JSON lines.

For each policy (the shipped ``cleaner`` and any training checkpoints given), acting by
argmax on every room of ``suite:test`` (100 generated rooms and the built-in rooms) beside
Zigzag, greedy, the LKH tour and boustrophedon decomposition (those registered):

- one line per policy with its suite aggregates (``components.evaluation.reports.aggregate``), its
  ``living20`` ratio, its distance, rotations and cleaning time over boustrophedon's (medians
  over the rooms), and ``targets``: each target of the issues (8, and 18's against
  boustrophedon), met or not;
- with several checkpoints (e.g. 3 training seeds of the recipe), one ``median`` line of
  their aggregates;
- with ``--clones`` (the behaviour clones the checkpoints' RL stage started from, in the same
  order), one ``rl_stage`` line per pair: medians over the rooms of the RL policy's distance,
  rotations, cleaning time and paper cost (minus the paper's return) over its clone's on the
  same room, and issue 18's target (cleaning time at least 3% below the clone's);
- one ``inference`` line: greedy steps per second of the shipped policy on 4096 envs of
  suite rooms (its observation transforms included).

Usage::

    python benchmarks/planners/policy_quality.py                       # the shipped policy
    python benchmarks/planners/policy_quality.py --checkpoints a.pt b.pt c.pt --max-rooms 20
    python benchmarks/planners/policy_quality.py --inference-only      # the speed line alone
    python benchmarks/planners/policy_quality.py --shipped '' --checkpoints rl0.pt rl1.pt --clones bc0.pt bc1.pt
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from torchrl.envs.utils import ExplorationType, set_exploration_type  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.suites import suite_rooms  # noqa: E402
from components.planners.base import PlannerContext  # noqa: E402
from components.planners.policy import PolicyPlanner  # noqa: E402
from pipeline.evaluate import evaluate_suite  # noqa: E402

CLASSICAL = ("zigzag", "greedy", "tour", "boustrophedon")
#: The issue's targets on the suite aggregates (argmax actions).
TARGETS = {
    "all_cleaned": lambda a, l20: a["rooms_cleaned"] == a["rooms"],
    "no_capped": lambda a, l20: a["capped"] == 0,
    "no_collisions": lambda a, l20: a["collisions"] == 0,
    "distance_vs_zigzag_median<=0.95": lambda a, l20: _le(a["distance_vs_zigzag_median"], 0.95),
    "living20_distance_vs_zigzag<=1.0": lambda a, l20: _le(l20, 1.0),
    "rotations_vs_zigzag_median<=1.0": lambda a, l20: _le(a["rotations_vs_zigzag_median"], 1.0),
    "distance_vs_bound_median<=1.15": lambda a, l20: _le(a["distance_vs_bound_median"], 1.15),
    "no_worse_than_boustrophedon_median": lambda a, l20: _le(a.get("distance_vs_boustrophedon_median"), 1.0),
    # Issue 18: what a robot pays, against boustrophedon decomposition (the commercial bar).
    "distance_vs_boustrophedon_median<=0.97": lambda a, l20: _le(a.get("distance_vs_boustrophedon_median"), 0.97),
    "distance_vs_bound_median<=1.08": lambda a, l20: _le(a["distance_vs_bound_median"], 1.08),
    "rotations_vs_boustrophedon_median<=1.0": lambda a, l20: _le(a.get("rotations_vs_boustrophedon_median"), 1.0),
    "cleaning_time_vs_boustrophedon_median<=0.95":
        lambda a, l20: _le(a.get("cleaning_time_vs_boustrophedon_median"), 0.95),
}


def _le(value: float | None, bound: float) -> bool:
    return value is not None and value <= bound


def _classical(names: list[str]) -> dict[str, object]:
    from hydra import compose, initialize_config_dir
    from hydra.utils import instantiate

    with initialize_config_dir(config_dir=str(Path(__file__).resolve().parents[2] / "pipeline" / "conf"),
                               version_base=None):
        cfg = compose("config")
    registry = cfg.planners
    return {n: instantiate(registry[n], _partial_=True)(PlannerContext()) for n in names if n in registry}


def _median_ratio(doc: dict, name: str, ref: str, key: str, *, both_cleaned: bool = False) -> float | None:
    """Median over the rooms ``ref`` cleaned (and ``name`` too, with ``both_cleaned``) of
    ``name``'s ``key`` over ``ref``'s on the same room; rooms where ``ref``'s value is 0 are
    left out (a return is negative: its ratio is taken where ``ref``'s is below 0)."""
    ratios = []
    for room in doc["rooms"]:
        entries = {p["planner"]: p for p in room["planners"]}
        mine, theirs = entries[name], entries.get(ref)
        if not theirs or theirs["cleaned_all"] != 1 or (both_cleaned and mine["cleaned_all"] != 1):
            continue
        value = theirs.get(key, 0)
        if (value < 0) if key == "paper_return" else (value > 0):
            ratios.append(mine[key] / value)
    return statistics.median(ratios) if ratios else None


def _vs_boustrophedon(doc: dict, name: str, key: str = "distance_m") -> float | None:
    """Median over the rooms boustrophedon cleaned of ``name``'s ``key`` over boustrophedon's."""
    return _median_ratio(doc, name, "boustrophedon", key)


def _living20(doc: dict, name: str) -> float | None:
    for room in doc["rooms"]:
        if room["map"] == "living20":
            entries = {p["planner"]: p for p in room["planners"]}
            return entries[name]["distance_m"] / entries["zigzag"]["distance_m"]
    return None


def _paired(doc: dict, name: str, ref: str) -> dict[str, float | None]:
    """Medians over the rooms both cleaned of ``name``'s figures over ``ref``'s on the same room."""
    keys = {"distance": "distance_m", "rotations": "rotations", "cleaning_time": "cleaning_time_s",
            "paper_cost": "paper_return"}  # a perfect episode's return is 0
    return {f"{label}_vs_clone_median": _median_ratio(doc, name, ref, key, both_cleaned=True)
            for label, key in keys.items()}


def rl_stage_lines(doc: dict, pairs: list[tuple[str, str]], suite: str) -> list[dict]:
    """One line per (RL policy, its clone) pair, with issue 18's RL-stage target."""
    lines = []
    for name, ref in pairs:
        line = {"bench": "policy_quality", "suite": suite, "rl_stage": name, "clone": ref, **_paired(doc, name, ref)}
        time_ratio = line["cleaning_time_vs_clone_median"]
        line["targets"] = {"cleaning_time_vs_clone_median<=0.97": time_ratio is not None and time_ratio <= 0.97}
        lines.append(line)
    return lines


def quality(policies: dict[str, PolicyPlanner], suite: str, max_rooms: int | None,
            pairs: list[tuple[str, str]] = ()) -> list[dict]:
    """One aggregate line per policy, each with its targets, then one line per RL/clone pair."""
    planners = {**policies, **_classical(list(CLASSICAL))}
    t0 = time.perf_counter()
    doc = evaluate_suite(suite, planners, max_rooms=max_rooms, progress=None, batched=True)
    lines = []
    for agg in doc["aggregates"]:
        line = {"bench": "policy_quality", "suite": suite, "rooms": agg["rooms"], **agg,
                "distance_vs_boustrophedon_median": _vs_boustrophedon(doc, agg["planner"]),
                "rotations_vs_boustrophedon_median": _vs_boustrophedon(doc, agg["planner"], "rotations"),
                "cleaning_time_vs_boustrophedon_median": _vs_boustrophedon(doc, agg["planner"], "cleaning_time_s"),
                "living20_distance_vs_zigzag": _living20(doc, agg["planner"])}
        if agg["planner"] in policies:
            line["targets"] = {k: bool(f(line, line["living20_distance_vs_zigzag"])) for k, f in TARGETS.items()}
        lines.append(line)
    lines.extend(rl_stage_lines(doc, list(pairs), suite))
    lines.append({"bench": "policy_quality", "suite_seconds": round(time.perf_counter() - t0, 1)})
    return lines


def inference(policy: PolicyPlanner, n_envs: int = 4096, steps: int = 50) -> dict:
    """Greedy steps per second of ``policy`` on ``n_envs`` rows cycling through suite rooms."""
    rooms = [r for r in suite_rooms("test") if max(r.height, r.width) <= 32]
    env = policy.wrap_env(CleaningEnv(rooms, n_envs, max_steps=10_000, seed=0))
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.step(policy(td)).get("next")  # warm-up: kernels compiled, tables built
        t0 = time.perf_counter()
        for _ in range(steps):
            td = env.step(policy(td)).get("next")
        seconds = time.perf_counter() - t0
    return {"bench": "policy_quality", "inference_n_envs": n_envs, "steps_per_s": round(n_envs * steps / seconds, 1),
            "torch_threads": torch.get_num_threads()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shipped", default="cleaner", help="shipped policy name ('' to skip)")
    parser.add_argument("--checkpoints", nargs="*", default=[], help="training checkpoints (e.g. 3 seeds)")
    parser.add_argument("--clones", nargs="*", default=[],
                        help="the clones the checkpoints' RL stage started from, in the same order")
    parser.add_argument("--suite", default="test")
    parser.add_argument("--max-rooms", type=int, default=None)
    parser.add_argument("--inference-only", action="store_true", help="only the inference line (a quiet timing)")
    args = parser.parse_args()
    policies: dict[str, PolicyPlanner] = {}
    if args.shipped:
        policies[f"shipped:{args.shipped}"] = PolicyPlanner.from_shipped(PlannerContext(), args.shipped)
    if args.clones and len(args.clones) != len(args.checkpoints):
        parser.exit(2, f"policy_quality: expected one clone per checkpoint, got {len(args.clones)} clones "
                       f"for {len(args.checkpoints)} checkpoints\n")
    pairs = []
    for i, path in enumerate(args.checkpoints):
        name = f"ckpt{i}:{Path(path).parent.name or Path(path).stem}"
        policies[name] = PolicyPlanner.from_checkpoint(path)
        if args.clones:
            pairs.append((name, f"clone{i}:{Path(args.clones[i]).stem}"))
            policies[pairs[-1][1]] = PolicyPlanner.from_checkpoint(args.clones[i])
    if args.inference_only:
        if not policies:
            parser.exit(2, "policy_quality: --inference-only needs a policy (--shipped or --checkpoints)\n")
        print(json.dumps(inference(next(iter(policies.values())))), flush=True)
        return
    lines = quality(policies, args.suite, args.max_rooms, pairs)
    for line in lines:
        print(json.dumps(line), flush=True)
    trained = [ln for ln in lines if ln.get("planner", "").startswith("ckpt")]
    if len(trained) > 1:
        keys = [k for k, v in trained[0].items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
        median = {k: statistics.median(ln[k] for ln in trained if ln[k] is not None) for k in keys}
        median["targets"] = {k: bool(f(median, median.get("living20_distance_vs_zigzag")))
                             for k, f in TARGETS.items()}
        print(json.dumps({"bench": "policy_quality", "planner": f"median of {len(trained)} checkpoints", **median}))
    if policies:
        print(json.dumps(inference(next(iter(policies.values())))), flush=True)


if __name__ == "__main__":
    main()
