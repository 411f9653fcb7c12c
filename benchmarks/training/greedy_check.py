"""The training loop's greedy check: today's rollout (``greedy_episodes``) against ``GreedyCheck``.

Two cases, each env built by the pipeline as training builds its eval env (``make_env``,
the cap ``greedy_cap``): ``empty5x5`` (``+experiment=paper_literal``: 1 row, fixed start,
raw DNUT, cap 27) and the recipe's bank of furnished 5x5 rooms (the default config: 32
rows, random starts, step DNUT, cap 4 steps a tile). The policy is PPO's freshly
initialised actor, which is capped in every row: the full-length check that most checks
before a solve are. Old and new calls alternate, ``--repeats`` of each; one JSON line per
case with the median milliseconds (wall and CPU: the machine is shared), their ratio, and
whether the results were equal every time.

Usage: ``python benchmarks/training/greedy_check.py [--repeats 40]``.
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
from hydra import compose, initialize_config_dir  # noqa: E402

from components.training.greedy.fast import GreedyCheck  # noqa: E402
from components.training.greedy.reference import greedy_episodes  # noqa: E402
from pipeline.build import make_env, make_trainer  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402
from pipeline.train.session import greedy_cap  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
CASES = {"empty5x5": ["+experiment=paper_literal"], "generated": []}


def _timed(fn) -> tuple[dict, float, float]:
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return out, (time.perf_counter() - wall) * 1e3, (time.process_time() - cpu) * 1e3


def run_case(name: str, overrides: list[str], repeats: int) -> dict:
    """Median ms of the old and the new check on two identical eval envs, alternating."""
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=["task=train", *overrides])
    torch.manual_seed(0)
    settings = load_settings(cfg)
    maps = settings.maps
    rows = 1 if settings.env.start == "fixed" and len(maps) == 1 else 32  # as pipeline/train/session.py
    old_env, new_env = (make_env(settings, maps, n_envs=rows, seed=1) for _ in range(2))
    policy = make_trainer(settings, old_env).policy
    cap = greedy_cap(settings)
    check = GreedyCheck(new_env, policy)
    times: dict[str, list[float]] = {"old_ms": [], "new_ms": [], "old_cpu_ms": [], "new_cpu_ms": []}
    equal = True
    for _ in range(3):  # warm-up: compiled kernels, path tables
        equal &= greedy_episodes(old_env, policy, cap) == check(cap)
    for _ in range(repeats):
        old, wall, cpu = _timed(lambda: greedy_episodes(old_env, policy, cap))
        times["old_ms"].append(wall)
        times["old_cpu_ms"].append(cpu)
        new, wall, cpu = _timed(lambda: check(cap))
        times["new_ms"].append(wall)
        times["new_cpu_ms"].append(cpu)
        equal &= old == new
    med = {k: round(statistics.median(v), 2) for k, v in times.items()}
    return {"bench": "greedy_check", "case": name, "rows": rows, "cap": cap, "fast": check.fast, **med,
            "speedup": round(med["old_ms"] / med["new_ms"], 1),
            "speedup_cpu": round(med["old_cpu_ms"] / med["new_cpu_ms"], 1), "equal": bool(equal),
            "repeats": repeats}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args()
    for name, overrides in CASES.items():
        print(json.dumps(run_case(name, overrides, args.repeats)), flush=True)


if __name__ == "__main__":
    main()
