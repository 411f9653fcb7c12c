"""``torch.compile`` of the PPO policy and loss on CPU (issue 28, point 3): one JSON line per case.

TorchRL's own PPO scripts offer ``compile=True``: ``torch.compile`` of the loss's update
and of the collecting policy. Here, on ``+experiment=paper_literal``'s trainer (the stack
``vs_peers`` times) and one collected batch:

- ``update_step``: one minibatch step of 4096 rows (``ClipPPOLoss``, backward, clip, Adam)
  with the loss module eager, with ``torch.compile(loss)`` (``loss``) and with the actor's
  and critic's MLPs compiled in place (``networks``; ``nn.Module.compile``);
- ``policy``: one ``collect_policy`` call on the env's 512 rows, eager against its network
  compiled in place.

Each compiled case reports the seconds of its first call (tracing and code generation:
what a run pays once; ``--cold`` gives inductor a fresh cache folder, else its on-disk cache
from earlier runs may serve it), the median milliseconds per call after it against eager's
on the same weights (in turn, ``--rounds`` rounds), dynamo's frame and graph-break counts
(a frame that falls back to eager shows as graph breaks or recompiles), and whether one call
gives eager's losses (``equal``: the loss values, bit for bit; inductor's fused kernels may
round differently, which would change the data a run learns from).

Usage: ``python benchmarks/training/compile_options.py [--rounds 30] [--cold] [--threads N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from torch import nn  # noqa: E402

from components.training.fast_policy import sampler_for  # noqa: E402
from components.training.loop import make_collector  # noqa: E402
from pipeline.build import make_env, make_trainer  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"


def _setup():
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=["+experiment=paper_literal", "train.progress=false"])
    cfg = load_settings(cfg)
    env = make_env(cfg, cfg.maps, seed=0)
    torch.manual_seed(0)
    trainer = make_trainer(cfg, env)
    collector = make_collector(env, trainer)
    batch = next(iter(collector)).clone()
    collector.shutdown()
    data = trainer.advantage(batch.select(*trainer.learn_keys, strict=False))
    minibatch = data.select(*trainer._loss_keys).reshape(-1)[:4096].clone()
    return cfg, env, minibatch, batch[:, 0].select(*trainer.collect_policy.in_keys).clone()


def _fresh(cfg, env):
    torch.manual_seed(0)  # the same weights every time
    return make_trainer(cfg, env)


def _step(trainer, loss):
    params = list(trainer.loss.parameters())

    def step(minibatch):
        out = loss(minibatch)
        total = out["loss_critic"] + out["loss_objective"] + out["loss_entropy"]
        trainer.optim.zero_grad(set_to_none=True)
        total.backward()
        nn.utils.clip_grad_norm_(params, trainer.config.max_grad_norm)
        trainer.optim.step()
        return [float(out[k]) for k in ("loss_objective", "loss_critic", "loss_entropy")]
    return step


def _reset() -> None:
    """A fresh dynamo: no compiled frames, no counts."""
    from torch._dynamo.utils import counters

    torch._dynamo.reset()
    counters.clear()


def _counters() -> dict:
    from torch._dynamo.utils import counters

    return {"frames": int(counters["stats"]["unique_graphs"]), "graph_breaks": int(sum(counters["graph_break"].values())),
            "recompiles": int(sum(counters["recompiles"].values()))}


def _compare(case: str, eager, compiled, arg, rounds: int, equal: bool, first_s: float) -> dict:
    times = {"eager": [], "compiled": []}
    for _ in range(rounds):
        for name, fn in (("eager", eager), ("compiled", compiled)):
            start = time.perf_counter()
            fn(arg)
            times[name].append(time.perf_counter() - start)
    eager_ms, compiled_ms = (statistics.median(times[k]) * 1e3 for k in ("eager", "compiled"))
    return {"bench": "compile_options", "case": case, "first_call_s": round(first_s, 2),
            "eager_ms": round(eager_ms, 3), "compiled_ms": round(compiled_ms, 3),
            "ratio_to_eager": round(compiled_ms / eager_ms, 3), "equal": equal, **_counters(),
            "threads": torch.get_num_threads()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=30)
    parser.add_argument("--cold", action="store_true", help="a fresh inductor cache folder")
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    args = parser.parse_args()
    if args.cold:
        os.environ["TORCHINDUCTOR_CACHE_DIR"] = tempfile.mkdtemp(prefix="inductor-")
    cfg, env, minibatch, obs = _setup()
    if args.threads is not None:  # after the env's first reset (numba's threads reset OpenMP's count)
        torch.set_num_threads(args.threads)
    for case in ("loss", "networks"):
        _reset()
        eager_trainer, compiled_trainer = _fresh(cfg, env), _fresh(cfg, env)
        if case == "loss":
            compiled_loss = torch.compile(compiled_trainer.loss)
        else:
            compiled_trainer.actor[0].module.compile()
            compiled_trainer.critic.module.compile()
            compiled_loss = compiled_trainer.loss
        eager, compiled = _step(eager_trainer, eager_trainer.loss), _step(compiled_trainer, compiled_loss)
        start = time.perf_counter()
        got = compiled(minibatch)
        first = time.perf_counter() - start
        equal = got == eager(minibatch)
        print(json.dumps(_compare(f"update_step/{case}", eager, compiled, minibatch, args.rounds, equal, first)),
              flush=True)
    _reset()
    eager_policy, compiled_trainer = _fresh(cfg, env).collect_policy, _fresh(cfg, env)
    compiled_trainer.actor[0].module.compile()
    compiled_policy = sampler_for(compiled_trainer.actor)  # built after the compile, so it calls it
    torch.manual_seed(1)
    start = time.perf_counter()
    got = compiled_policy(obs.clone())["logits"]
    first = time.perf_counter() - start
    equal = torch.equal(got, eager_policy(obs.clone())["logits"])
    print(json.dumps(_compare("policy/network", lambda td: eager_policy(td.clone()),
                              lambda td: compiled_policy(td.clone()), obs, args.rounds, equal, first)), flush=True)


if __name__ == "__main__":
    main()
