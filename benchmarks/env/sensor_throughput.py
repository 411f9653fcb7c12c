"""Range-sensor throughput: env steps/s with the known map, beside the full-map env, JSON lines.

Usage: ``python benchmarks/env/sensor_throughput.py [--quick] [--vs-tree /path/to/other/checkout]``.

- ``case: env``: ``CleaningEnv`` on ``living20``, N = 4096, random actions through
  ``step_and_maybe_reset`` (the EnvBase API), at sensor radius off (the full map), 1, 2, 4
  and 8 (the default lidar footprint; Euclidean and Chebyshev 4 too). The cases take turns within each repeat; the
  median of the repeats is printed, and ``x_full``, the median over the repeats of the
  ratio to the sensor-off env timed in the same repeat, compares like with like on a
  shared machine.
- ``case: variant_all``: the same through ``variant=all``'s observation stack (TL and
  DNUT by path with the ``step`` encoding, as the pipeline's default), sensor off and at
  radius 4: whole steps/s, and the milliseconds of one batched call of each transform
  on the same state.
- ``case: full_vs_tree`` (with ``--vs-tree``): the sensor-off env of this checkout against
  the same code of another checkout (e.g. the branch point), each in its own process, in
  turn: the ratio says whether the full-map env got slower.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from torchrl.envs import TransformedEnv  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.loader import load_map  # noqa: E402
from components.transforms.compose import make_transforms, policy_keys, variant_transforms  # noqa: E402

MAP, N_ENVS = "living20", 4096
SENSORS = ((None, "lidar"), (1, "lidar"), (2, "lidar"), (4, "lidar"), (8, "lidar"), (4, "euclidean"),
           (4, "chebyshev"))


class Loop:
    """A warmed-up random-action ``step_and_maybe_reset`` loop over one env."""

    def __init__(self, env, steps: int = 50) -> None:
        self.env, self.steps = env, steps
        self.actions = torch.randint(8, (steps, *env.batch_size))
        self.td = env.reset()
        self.run(20)  # compiled kernels, allocator

    def run(self, steps: int) -> None:
        for i in range(steps):
            self.td["action"] = self.actions[i % self.steps]
            _, self.td = self.env.step_and_maybe_reset(self.td)

    def rate(self, seconds: float) -> float:
        steps, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            self.run(self.steps)
            steps += self.steps
        return steps * self.env.batch_size.numel() / elapsed


def in_turn(loops: dict[str, Loop], seconds: float, repeats: int) -> tuple[dict[str, float], dict[str, float]]:
    """Median steps/s of each loop, the loops taking turns within every repeat, and the
    median over the repeats of each loop's ratio to the first loop's rate in that repeat."""
    rates: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(repeats):
        for name, loop in loops.items():
            rates[name].append(loop.rate(seconds))
    first = rates[next(iter(loops))]
    ratios = {name: statistics.median(a / b for a, b in zip(r, first)) for name, r in rates.items()}
    return {name: statistics.median(r) for name, r in rates.items()}, ratios


def env_cases(seconds: float, repeats: int, quick: bool) -> None:
    gmap = load_map(MAP)
    sensors = SENSORS[:4] if quick else SENSORS
    loops = {f"{r}/{m}": Loop(CleaningEnv(gmap, N_ENVS, seed=0, sensor_radius=r, sensor_metric=m))
             for r, m in sensors}
    rates, ratios = in_turn(loops, seconds, repeats)
    for (radius, metric), name in zip(sensors, loops):
        row = {"case": "env", "map": MAP, "n_envs": N_ENVS, "sensor_radius": radius,
               "sensor_metric": metric if radius else None, "steps_per_s": round(rates[name], 1),
               "x_full": round(ratios[name], 3)}
        print(json.dumps(row), flush=True)


def stack_env(radius: int | None) -> TransformedEnv:
    transforms = [t for t in variant_transforms("all", dnut_encoding="step") if policy_keys([t])]
    return TransformedEnv(CleaningEnv(load_map(MAP), N_ENVS, seed=0, sensor_radius=radius),
                          make_transforms(transforms))


def call_ms(transform, td, repeats: int = 20) -> float:
    """Median milliseconds of one batched ``_call`` of ``transform`` on a copy of ``td``."""
    times = []
    for _ in range(repeats):
        copy = td.clone(False)
        start = time.perf_counter()
        transform._call(copy)
        times.append(time.perf_counter() - start)
    return statistics.median(times) * 1e3


def variant_cases(seconds: float, repeats: int) -> None:
    loops = {"full": Loop(stack_env(None)), "radius 4": Loop(stack_env(4))}
    rates, ratios = in_turn(loops, seconds, repeats)
    for name, loop in loops.items():
        loop.run(200)  # an explored state, as in training
        state = loop.env.base_env._pack({})
        per = {type(t).__name__: round(call_ms(t, state), 3) for t in loop.env.transform if policy_keys([t])}
        row = {"case": "variant_all", "map": MAP, "n_envs": N_ENVS, "sensor_radius": 4 if name != "full" else None,
               "steps_per_s": round(rates[name], 1), "x_full": round(ratios[name], 3), "call_ms": per}
        print(json.dumps(row), flush=True)


#: The sensor-off env, in the API every checkout has; prints its steps/s.
_FULL_SNIPPET = """
import sys, time, components, torch
from components.env.env import CleaningEnv
from components.env.maps.loader import load_map
env = CleaningEnv(load_map("{map}"), {n}, seed=0)
actions = torch.randint(8, (50, {n}))
td = env.reset()
for i in range(20):
    td["action"] = actions[i % 50]; _, td = env.step_and_maybe_reset(td)
steps, start = 0, time.perf_counter()
while (elapsed := time.perf_counter() - start) < {seconds}:
    for i in range(50):
        td["action"] = actions[i]; _, td = env.step_and_maybe_reset(td)
    steps += 50
print(steps * {n} / elapsed)
"""


def tree_rate(tree: Path, seconds: float) -> float:
    code = _FULL_SNIPPET.format(map=MAP, n=N_ENVS, seconds=seconds)
    out = subprocess.run([sys.executable, "-c", code], cwd=tree, capture_output=True, text=True, check=True,
                         env={**os.environ, "PYTHONPATH": str(tree)})
    return float(out.stdout.strip().splitlines()[-1])


def tree_case(other: Path, seconds: float, repeats: int) -> None:
    pairs = [(tree_rate(ROOT, seconds), tree_rate(other, seconds)) for _ in range(repeats)]
    row = {"case": "full_vs_tree", "map": MAP, "n_envs": N_ENVS, "tree": str(other),
           "steps_per_s": round(statistics.median(p[0] for p in pairs), 1),
           "other_steps_per_s": round(statistics.median(p[1] for p in pairs), 1),
           "x_other": round(statistics.median(a / b for a, b in pairs), 3)}
    print(json.dumps(row), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases, shorter timing")
    parser.add_argument("--seconds", type=float, default=None, help="timing per repeat and case")
    parser.add_argument("--repeats", type=int, default=5, help="repeats (the median is printed)")
    parser.add_argument("--vs-tree", type=Path, default=None, help="another checkout to time the full env against")
    args = parser.parse_args()
    seconds = args.seconds or (0.3 if args.quick else 1.0)
    repeats = 3 if args.quick else args.repeats
    torch.manual_seed(0)
    env_cases(seconds, repeats, args.quick)
    variant_cases(seconds, repeats)
    if args.vs_tree is not None:
        tree_case(args.vs_tree.resolve(), seconds, repeats)


if __name__ == "__main__":
    main()
