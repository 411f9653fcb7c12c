"""Env throughput: steps per second through the EnvBase API, one JSON line per case.

Usage: ``python benchmarks/env/env_throughput.py [--quick]``. Random actions, a
``step_and_maybe_reset`` loop, median of five repeats; every case in one run so the
ratios compare like with like on a shared, noisy machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402

from benchmarks.peers.reference_env import ReferenceCleaningEnv  # noqa: E402
from components.env.env import CleaningEnv  # noqa: E402
from components.env.maps.loader import load_map  # noqa: E402

MAPS = ("empty5x5", "living20")
N_ENVS = (1, 64, 1024, 4096)


def steps_per_s(env, n_envs: int, seconds: float, repeats: int = 5) -> float:
    """Median steps/s of a random-action ``step_and_maybe_reset`` loop."""
    shape = env.batch_size
    actions = torch.randint(8, (256, *shape))
    td = env.reset()
    for i in range(20):  # warm-up: compiled kernels, allocator
        td["action"] = actions[i % 256]
        _, td = env.step_and_maybe_reset(td)
    rates = []
    for _ in range(repeats):
        steps, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < seconds:
            for i in range(50):
                td["action"] = actions[i]
                _, td = env.step_and_maybe_reset(td)
            steps += 50
        rates.append(steps * n_envs / elapsed)
    return statistics.median(rates)


def cases(quick: bool) -> list[tuple[str, str, int, Callable]]:
    out = []
    for name in MAPS:
        gmap = load_map(name)
        out.append(("reference", name, 1, lambda g=gmap: ReferenceCleaningEnv(g)))
        for n in (N_ENVS[:2] + N_ENVS[-1:]) if quick else N_ENVS:
            out.append(("batched", name, n, lambda g=gmap, n=n: CleaningEnv(g, n, seed=0)))
    return out


def extra_cases() -> list[tuple[str, str, int, Callable]]:
    """The observation stack of variant ``all`` (TL + path-distance DNUT) on living20."""
    try:
        from components.transforms.compose import benchmark_env
    except ImportError:
        return []
    return [("batched+tl+dnut", "living20", 4096, lambda: benchmark_env(load_map("living20"), 4096))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases, shorter timing")
    parser.add_argument("--seconds", type=float, default=None, help="timing per repeat")
    args = parser.parse_args()
    seconds = args.seconds or (0.3 if args.quick else 1.0)
    torch.manual_seed(0)
    reference: dict[str, float] = {}
    for impl, name, n, make in cases(args.quick) + extra_cases():
        rate = steps_per_s(make(), n, seconds)
        row = {"impl": impl, "map": name, "n_envs": n, "steps_per_s": round(rate, 1)}
        if impl == "reference":
            reference[name] = rate
        elif name in reference:
            row["x_reference"] = round(rate / reference[name], 1)
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
