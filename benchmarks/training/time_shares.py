"""Where a ``vs_peers`` run of this project's trainer spends its time (issue 19, point 4).

The ``empty5x5`` task of ``benchmarks/training/vs_peers.py`` (``+experiment=paper_literal``, a greedy
check after every update, MLflow logging), run until solved through the main job's ``train``,
with the wall time of each part summed by wrapping its entry point: the env step
(``step_and_maybe_reset``: the env, its transforms and TorchRL's partial resets), the
policy's forward while collecting, the ES hold, the PPO update (``PPOTrainer.update``: GAE,
``ClipPPOLoss``, backward, optimiser) and the greedy check; ``other`` is the rest of the run
of the training loop (``train_loop``: the Collector's own bookkeeping, episode stats, MLflow
metrics, checkpoints); the shares are of the loop's wall time (``loop_s``; ``seconds`` is the
whole ``train`` call, with its run set-up and final logging). One JSON line per seed;
``--mode steady`` times the fixed 400k-frame run without checks.

``--clock cpu`` sums the thread's CPU time instead of wall time (for a busy machine; with
``OMP_NUM_THREADS=1``).

Usage: ``python benchmarks/training/time_shares.py [--seeds 0 1 2] [--mode solve|steady] [--clock wall|cpu]``.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
from torchrl.envs import EnvBase  # noqa: E402

from benchmarks.training.vs_peers import TASKS, _config, plan, warm_up  # noqa: E402
from components.training.elite_hold import EliteHold  # noqa: E402
from components.training.greedy.fast import GreedyCheck  # noqa: E402
from components.training.fast_policy import CategoricalSampler  # noqa: E402
from components.training.ppo import PPOTrainer  # noqa: E402
from pipeline.train import train  # noqa: E402

#: ``wall``: elapsed time; ``cpu``: this thread's CPU time, which leaves out the time other
#: jobs hold the cores (compare parts on a busy machine with it, and run with
#: ``OMP_NUM_THREADS=1`` so that one thread does all the work).
CLOCKS = {"wall": time.perf_counter, "cpu": time.thread_time}
PARTS = {"env_step": (EnvBase, "step_and_maybe_reset"), "policy": (CategoricalSampler, "forward"),
         "es_hold": (EliteHold, "__call__"), "update": (PPOTrainer, "update"),
         "greedy_check": (GreedyCheck, "__call__")}


def _timed(spent: dict[str, float], name: str, fn, active: list[str], clock=time.perf_counter):
    """``fn`` with its wall time added to ``spent[name]``; a call inside another timed part
    (the policy inside the greedy check) counts for the outer part only."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if active:
            return fn(*args, **kwargs)
        active.append(name)
        start = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[name] += clock() - start
            active.pop()
    return wrapper


def shares(tmp: Path, seed: int, mode: str, clock: str = "wall") -> dict:
    """Seconds per part of one run (``mode``: ``solve`` or ``steady``) and their shares, on the
    ``clock`` (``CLOCKS``)."""
    p = plan(TASKS["empty5x5"], tiny=False)
    extra = {"solve": ["train.eval_every=1", f"train.frames={p.solve_frames}"],
             "steady": ["train.eval_every=0", f"train.frames={p.steady_frames}", "tracking.run_suffix=-s"]}[mode]
    spent: dict[str, float] = defaultdict(float)
    active: list[str] = []
    originals = {name: getattr(cls, attr) for name, (cls, attr) in PARTS.items()}
    tick = CLOCKS[clock]
    for name, (cls, attr) in PARTS.items():
        setattr(cls, attr, _timed(spent, name, originals[name], active, tick))
    import pipeline.train as train_module

    loop = train_module.train_loop
    train_module.train_loop = _timed(spent, "loop", loop, [], tick)  # its own guard: the parts run inside it
    try:
        start = time.perf_counter()
        result = train(_config(tmp, seed, p.overrides + extra + [f"tracking.run_suffix=-shares-{mode}-{seed}"]))
        result["tracker"].finish()
        total = time.perf_counter() - start
    finally:
        train_module.train_loop = loop
        for name, (cls, attr) in PARTS.items():
            setattr(cls, attr, originals[name])
    s = result["summary"]
    parts = {k: round(spent[k], 3) for k in PARTS}
    parts["other"] = round(spent["loop"] - sum(spent[k] for k in PARTS), 3)
    return {"bench": "time_shares", "task": "empty5x5", "mode": mode, "clock": clock, "seed": seed,
            "seconds": round(total, 2),
            "loop_s": round(spent["loop"], 3), "frames": s["frames"], "solved_at_s": s["solved_at_s"],
            "parts_s": parts, "shares": {k: round(v / spent["loop"], 3) for k, v in parts.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--mode", choices=["solve", "steady"], default="solve")
    parser.add_argument("--clock", choices=list(CLOCKS), default="wall")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as name:
        tmp = Path(name)
        warm_up(tmp, plan(TASKS["empty5x5"], tiny=False), "this")
        for seed in args.seeds:
            print(json.dumps(shares(tmp, seed, args.mode, args.clock)), flush=True)


if __name__ == "__main__":
    main()
