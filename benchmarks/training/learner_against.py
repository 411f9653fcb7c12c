"""The learner's parts of today against an older commit's, in turn in one process: one JSON line per part.

Issue 28, point 3. Two trainers of ``+experiment=paper_literal`` (the stack ``vs_peers``
times), today's ``PPOTrainer`` and ``EliteHold`` and those of ``COMMIT`` (its
``components`` imported beside today's by ``benchmarks/_baseline.py``), get the same
batches: ``--batches`` collected batches of today's env and ``collect_policy`` (seed 0),
each handed to both ES holds, and each hold's release to its trainer's ``update``, today's
and the commit's in turn, the global RNG reseeded alike before each update (its minibatch
order). Both trainers start from the same weights. Per part (``es_hold``, ``update``): the
median milliseconds per call on the wall clock and on this thread's CPU clock (the one to
read on a busy machine; run with ``OMP_NUM_THREADS=1``), their ratios today/commit, and
whether the two sides gave the same results bit for bit (``equal``: the released batches;
the losses of every update and the final weights).

Usage: ``python benchmarks/training/learner_against.py --against COMMIT [--batches 40] [--threads N]``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

from benchmarks._baseline import load_components  # noqa: E402
from components.training.loop import make_collector  # noqa: E402
from pipeline.build import elite_marker, make_env, make_trainer  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def _trainers(cfg, env, base_pkg):
    """Today's trainer (``make_trainer``) and the commit's, built from the same config and seed."""
    torch.manual_seed(0)
    today = make_trainer(load_settings(cfg), env)
    node = OmegaConf.to_container(cfg.algo.config, resolve=True)
    node["_target_"] = node["_target_"].replace("components.", f"{base_pkg.__name__}.", 1)
    ppo = importlib.import_module(f"{base_pkg.__name__}.training.ppo")
    torch.manual_seed(0)
    base = ppo.PPOTrainer(int(env.observation_spec["observation"].shape[-1]), env.action_spec, instantiate(node))
    return today, base


def _timed(fn, *args):
    wall, cpu = time.perf_counter(), time.thread_time()
    out = fn(*args)
    return out, time.perf_counter() - wall, time.thread_time() - cpu


def _same(a, b) -> bool:
    keys = sorted(a.keys(True, True), key=str)
    return keys == sorted(b.keys(True, True), key=str) and all(torch.equal(a.get(k), b.get(k)) for k in keys)


def run(commit: str, batches: int, threads: int | None = None) -> list[dict]:
    """Time and compare both sides' ES hold and update over ``batches`` collected batches."""
    base_pkg = load_components(commit)
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=["+experiment=paper_literal", "train.progress=false"])
    settings = load_settings(cfg)
    env = make_env(settings, settings.maps, seed=0)
    today, base = _trainers(cfg, env, base_pkg)
    holds = {"today": elite_marker(settings, env),
             "base": importlib.import_module(f"{base_pkg.__name__}.training.elite_hold").EliteHold(
                 int(env.batch_size[0]))}
    trainers = {"today": today, "base": base}
    times = {(part, side, clock): [] for part in ("es_hold", "update") for side in trainers for clock in (0, 1)}
    equal = {"es_hold": True, "update": True}
    collector = make_collector(env, today)
    if threads is not None:  # after the env's first reset, whose numba threads reset OpenMP's count
        torch.set_num_threads(threads)
    for i, batch in enumerate(collector):
        if i == batches:
            break
        learn = batch.select(*today.learn_keys, strict=False).clone()
        released, losses = {}, {}
        for side in (("today", "base") if i % 2 == 0 else ("base", "today")):
            released[side], wall, cpu = _timed(holds[side], learn)
            times["es_hold", side, 0].append(wall)
            times["es_hold", side, 1].append(cpu)
            if released[side].batch_size.numel():
                torch.manual_seed(i)
                losses[side], wall, cpu = _timed(trainers[side].update, released[side])
                times["update", side, 0].append(wall)
                times["update", side, 1].append(cpu)
        equal["es_hold"] &= _same(released["today"], released["base"])
        equal["update"] &= losses.get("today") == losses.get("base")
    collector.shutdown()
    weights = [torch.equal(a, b) for a, b in zip(today.actor.state_dict().values(), base.actor.state_dict().values())]
    equal["update"] &= all(weights)
    rows = []
    for part in ("es_hold", "update"):
        med = {(side, clock): statistics.median(times[part, side, clock]) * 1e3 for side in trainers for clock in (0, 1)}
        rows.append({"bench": "learner_against", "part": part, "against": commit, "calls": len(times[part, "today", 0]),
                     "today_ms": round(med["today", 0], 3), "base_ms": round(med["base", 0], 3),
                     "ratio_to_base": round(med["today", 0] / med["base", 0], 3),
                     "today_cpu_ms": round(med["today", 1], 3), "base_cpu_ms": round(med["base", 1], 3),
                     "cpu_ratio_to_base": round(med["today", 1] / med["base", 1], 3), "equal": equal[part],
                     "threads": torch.get_num_threads()})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, help="the commit to compare with")
    parser.add_argument("--batches", type=int, default=40)
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = parser.parse_args()
    for row in run(args.against, args.batches, args.threads):
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
