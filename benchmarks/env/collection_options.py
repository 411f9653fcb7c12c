"""Collection options of TorchRL 0.14 (issue 19, point 3): ms per batch, one JSON line per option.

The default recipe's training env (``compose("config")``: ``variant=all``, 512 generated 5x5
rooms, random starts), built as ``pipeline/train.py`` builds it (``make_env``), and PPO's
``collect_policy``. Batches of 8192 frames (512 envs x 16 steps). Options:

- ``today``: the Collector as ``components/training/loop.py`` makes it;
- ``use_buffers``: the same with ``use_buffers=True`` (a preallocated ``[512, 16]`` batch the
  steps are written into). Today's call leaves it at ``None``, which TorchRL 0.14 resolves to
  ``not env._has_dynamic_specs and replay_buffer is None``, i.e. ``True`` here: the
  ``use_buffers_resolved`` field shows what each Collector ended up with;
- ``auto_reset``: TorchRL's auto-resetting env (``AutoResetEnv`` + ``AutoResetTransform``,
  what ``EnvBase(..., auto_reset=True)`` builds). It needs an env whose ``_step`` resets done
  rows itself, which ``CleaningEnv`` does not: the benchmark builds a subclass here
  (``_AutoResettingCleaningEnv``) under today's transforms, ``replace=False``;
- ``raw``: ``env.step_and_maybe_reset`` in a Python loop with the policy, no Collector (a floor).

All run interleaved (one batch of each in turn, ``--batches`` rounds after a warm-up); each
line has the median ms per batch and its ratio to ``today``. Before timing, each option
collects ``--check`` batches from the same seeds (env seed 0, torch seed 1) and compares
``action``, ``observation``, ``("next", "observation")``, ``("next", "reward")`` and
``("next", "done")`` with today's (``torch.equal``; ``check_dones`` counts the episode ends
in that window, so resets are covered).
A last line times one 512-env step of the env with its transforms against the base
``CleaningEnv`` alone (random actions, ``step_and_maybe_reset``), for the transforms' share,
and one ``collect_policy`` call on those 512 rows.

``--against COMMIT`` (issue 19's transform changes) times instead, in one process, one
512-env step of today's transforms against those of ``COMMIT`` (``benchmarks/_baseline.py``
imports that commit's ``components`` beside today's: its ``CleaningEnv`` and transforms), in turn,
for the default recipe and ``+experiment=paper_literal`` (the stack ``vs_peers`` times),
with random actions; each line has both medians, their ratio and whether the two stacks
gave equal outputs (``torch.equal`` on every key of ``next`` over the timed steps).

``--vs-numba`` times one 512-env step of the ``paper_literal`` stack through TorchRL
(``step_and_maybe_reset``, transforms included) against the peers' numba env
(``benchmarks/peers/env.py``, ``PeerCleaningEnv.step``, the same rules, observations and
shaping, auto-resetting), in turn, random actions: issue 19's target is at most 4x.

Usage: ``python benchmarks/env/collection_options.py [--batches 40] [--check 40] [--against COMMIT] [--vs-numba]``.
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
from tensordict import TensorDictBase  # noqa: E402
from torchrl.collectors import Collector  # noqa: E402
from torchrl.envs import TransformedEnv  # noqa: E402
from torchrl.envs.transforms import AutoResetEnv, AutoResetTransform  # noqa: E402
from torchrl.envs.utils import ExplorationType, set_exploration_type  # noqa: E402

from components.env.env import CleaningEnv  # noqa: E402
from components.transforms.compose import make_transforms  # noqa: E402
from pipeline import build  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
STEPS = 16  # frames_per_batch / n_envs
_OBS_STATE = ("grid", "position", "heading", "map_id", "step_count", "dirty_left")


class _AutoResettingCleaningEnv(CleaningEnv):
    """``CleaningEnv`` whose ``_step`` resets its done rows (TorchRL's auto-reset contract).

    The step's ``next`` then holds the new episode's first state in the done rows;
    ``AutoResetTransform`` caches it and ``AutoResetEnv`` hands it back at the reset that
    ``step_and_maybe_reset`` still calls, instead of drawing a new start.
    """

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        out = super()._step(tensordict)
        done = out.get("done").squeeze(-1)
        if done.any():
            fresh = CleaningEnv._reset(self, out.empty().set("_reset", done.unsqueeze(-1)))
            for key in _OBS_STATE:  # full state: rows not reset keep theirs
                out.set(key, fresh.get(key))
        return out

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        if tensordict is not None and "_reset" in tensordict.keys():
            return tensordict.copy()  # the step reset these rows already
        return super()._reset(tensordict, **kwargs)


def _config():
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return compose("config")


_SETTINGS: dict[int, object] = {}


def _settings(cfg):
    """The pipeline's settings of ``cfg``, loaded once (they generate the training bank)."""
    if id(cfg) not in _SETTINGS:
        _SETTINGS[id(cfg)] = load_settings(cfg)
    return _SETTINGS[id(cfg)]


def training_maps(cfg):
    return _settings(cfg).maps


def make_env(cfg, maps, **kwargs):
    return build.make_env(_settings(cfg), maps, **kwargs)


def make_trainer(cfg, env):
    return build.make_trainer(_settings(cfg), env)


def _auto_reset_env(cfg, maps, seed: int) -> TransformedEnv:
    """``make_env``'s stack over ``AutoResetEnv(_AutoResettingCleaningEnv)``."""
    base = build.base_env(_settings(cfg).env, maps, seed=seed, map_sampling="random" if len(maps) > 1 else "cycle")
    base.__class__ = _AutoResettingCleaningEnv  # same state and specs, the auto-resetting step
    inner = AutoResetEnv(base, AutoResetTransform(replace=False))
    return TransformedEnv(inner, make_transforms(_settings(cfg).variant.make_transforms()))


class _Raw:
    """``step_and_maybe_reset`` and the policy in a loop: ``next(it)`` is one ``[N, 16]`` batch."""

    def __init__(self, env, policy) -> None:
        self.env, self.policy, self.td = env, policy, env.reset()

    def __iter__(self):
        return self

    @torch.no_grad()
    def __next__(self) -> TensorDictBase:
        steps = []
        with set_exploration_type(ExplorationType.RANDOM):
            for _ in range(STEPS):
                self.td = self.policy(self.td)
                data, self.td = self.env.step_and_maybe_reset(self.td)
                steps.append(data)
        return torch.stack(steps, dim=-1)


def _collector(env, policy, frames: int, **extra) -> Collector:
    return Collector(env, policy, frames_per_batch=frames, total_frames=-1, auto_register_policy_transforms=False,
                     return_same_td=True, track_traj_ids=False, **extra)


def make_option(name: str, cfg, maps, policy, frames: int, seed: int = 0):
    """``(iterator, collector or None)`` of option ``name`` on a fresh env of seed ``seed``."""
    if name == "raw":
        return _Raw(make_env(cfg, maps, seed=seed), policy), None
    env = _auto_reset_env(cfg, maps, seed) if name == "auto_reset" else make_env(cfg, maps, seed=seed)
    collector = _collector(env, policy, frames, **({"use_buffers": True} if name == "use_buffers" else {}))
    return iter(collector), collector


KEYS = ("action", "observation", ("next", "observation"), ("next", "reward"), ("next", "done"))


def _batches(name: str, cfg, maps, policy, frames: int, n: int):
    """The first ``n`` batches of option ``name`` (env seed 0, torch seed 1), ``KEYS`` only."""
    it, _ = make_option(name, cfg, maps, policy, frames)
    torch.manual_seed(1)
    for _ in range(n):
        batch = next(it)
        yield {k: batch.get(k).clone() for k in KEYS}


def _equal(reference: list[dict], batches) -> dict:
    """Per key: every batch ``torch.equal`` to today's (NaN-filled rows count as unequal)."""
    same = dict.fromkeys(KEYS, True)
    for ref, got in zip(reference, batches, strict=True):
        for k in KEYS:
            same[k] &= torch.equal(ref[k], got[k])
    return {"/".join(k) if isinstance(k, tuple) else k: v for k, v in same.items()}


def step_share(cfg, maps, policy, repeats: int = 7, block: int = 50) -> dict:
    """Median us of one 512-env ``step_and_maybe_reset``: env + transforms against the base env,
    and of one ``collect_policy`` call on the 512 rows (the rest of a collected step)."""
    full, base = make_env(cfg, maps, seed=0), make_env(cfg, maps, seed=0).base_env
    n = full.batch_size[0]
    actions = torch.randint(8, (block, n))
    tds = {"full": full.reset(), "base": base.reset()}
    envs = {"full": full, "base": base}
    times: dict[str, list[float]] = {"full": [], "base": []}
    for r in range(repeats + 1):
        for key, env in envs.items():
            td = tds[key]
            start = time.perf_counter()
            for i in range(block):
                td["action"] = actions[i]
                _, td = env.step_and_maybe_reset(td)
            if r:  # the first round warms up
                times[key].append((time.perf_counter() - start) / block * 1e6)
            tds[key] = td
    full_us, base_us = statistics.median(times["full"]), statistics.median(times["base"])
    td, policy_times = tds["full"], []
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        for r in range(repeats + 1):
            start = time.perf_counter()
            for _ in range(block):
                policy(td)
            if r:
                policy_times.append((time.perf_counter() - start) / block * 1e6)
    return {"bench": "collection_options", "case": "one_step", "n_envs": n, "env_transforms_us": round(full_us, 1),
            "base_env_us": round(base_us, 1), "transforms_share": round(1 - base_us / full_us, 3),
            "policy_us": round(statistics.median(policy_times), 1)}


RECIPES = {"default": [], "paper_literal": ["+experiment=paper_literal"]}


def _baseline_env(cfg, maps, base_pkg, seed: int = 0) -> TransformedEnv:
    """``make_env``'s env with the ``CleaningEnv``, transforms and ``make_transforms`` of ``base_pkg``."""
    from hydra.utils import instantiate
    from omegaconf import OmegaConf

    compose_mod = importlib.import_module(f"{base_pkg.__name__}.transforms.compose")
    env_cls = importlib.import_module(f"{base_pkg.__name__}.env.env").CleaningEnv
    node = OmegaConf.to_container(cfg.variant.transforms, resolve=True)
    for t in node:
        t["_target_"] = t["_target_"].replace("components.", f"{base_pkg.__name__}.", 1)
    grid_map = importlib.import_module(f"{base_pkg.__name__}.env.maps.grid_map").GridMap
    maps = [grid_map(m.obstacles, None if m.auto_start else m.start, m.heading, m.name, m.block_corner_cutting)
            for m in maps]  # its own GridMap class
    e, r = cfg.env, cfg.env.rewards  # make_base_env's arguments
    base = env_cls(maps, int(e.n_envs), max_steps=int(e.max_steps), start=_settings(cfg).env.start,
                   map_sampling="random" if len(maps) > 1 else "cycle",
                   block_corner_cutting=bool(e.block_corner_cutting), reward_dirty=float(r.dirty),
                   reward_clean=float(r.clean), reward_obstacle=float(r.obstacle),
                   reward_per_turn=float(r.per_turn), device=str(cfg.device), seed=seed)
    return TransformedEnv(base, compose_mod.make_transforms(list(instantiate(node))))


def step_against(commit: str, repeats: int = 30, block: int = 20) -> list[dict]:
    """Per recipe: median us of one 512-env ``step_and_maybe_reset``, today's transforms and
    ``commit``'s in turn in this process, and whether their outputs are equal."""
    from benchmarks._baseline import load_components

    base_pkg = load_components(commit)
    rows = []
    for recipe, overrides in RECIPES.items():
        with initialize_config_dir(config_dir=str(CONF), version_base=None):
            cfg = compose("config", overrides=overrides)
        maps = training_maps(cfg)
        envs = {"today": make_env(cfg, maps, seed=0), "base": _baseline_env(cfg, maps, base_pkg)}
        tds = {k: e.reset() for k, e in envs.items()}
        actions = torch.randint(8, (block, envs["today"].batch_size[0]), generator=torch.Generator().manual_seed(0))
        times: dict[str, list[float]] = {k: [] for k in envs}
        equal = True
        for r in range(repeats + 2):  # 2 warm-up rounds
            outs = {}
            # In turn, the order swapped every round: the side stepped first ran up to 16% slower
            # (the same code against itself, --against HEAD), so a fixed order biased the ratio.
            for key, env in (list(envs.items()) if r % 2 == 0 else list(envs.items())[::-1]):
                td, steps = tds[key], []
                start = time.perf_counter()
                for i in range(block):
                    td["action"] = actions[i]
                    data, td = env.step_and_maybe_reset(td)
                    steps.append(data.get("next"))
                if r >= 2:
                    times[key].append((time.perf_counter() - start) / block * 1e6)
                tds[key], outs[key] = td, steps
            equal &= all(a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a.keys(True, True))
                         for a, b in zip(outs["today"], outs["base"]))
        today, base = statistics.median(times["today"]), statistics.median(times["base"])
        rows.append({"bench": "collection_options", "case": "step_against", "recipe": recipe, "against": commit,
                     "n_envs": int(envs["today"].batch_size[0]), "today_us": round(today, 1),
                     "base_us": round(base, 1), "ratio_to_base": round(today / base, 3), "equal": equal,
                     "steps": (repeats + 2) * block})
    return rows


def step_vs_numba(repeats: int = 30, block: int = 20) -> dict:
    """Median us of one 512-env step: the TorchRL env + transforms against ``PeerCleaningEnv``."""
    from benchmarks.training.vs_peers import peer_env

    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=RECIPES["paper_literal"])
    maps = training_maps(cfg)
    env, peer = make_env(cfg, maps, seed=0), peer_env(cfg, maps, seed=0)
    n = env.batch_size[0]
    actions = torch.randint(8, (block, n), generator=torch.Generator().manual_seed(0))
    peer_actions = actions.numpy()
    td = env.reset()
    peer.reset()
    times: dict[str, list[float]] = {"torchrl": [], "numba": []}
    for r in range(repeats + 2):
        start = time.perf_counter()
        for i in range(block):
            td["action"] = actions[i]
            _, td = env.step_and_maybe_reset(td)
        mid = time.perf_counter()
        for i in range(block):
            peer.step(peer_actions[i])
        if r >= 2:
            times["torchrl"].append((mid - start) / block * 1e6)
            times["numba"].append((time.perf_counter() - mid) / block * 1e6)
    ours, theirs = statistics.median(times["torchrl"]), statistics.median(times["numba"])
    return {"bench": "collection_options", "case": "vs_numba", "recipe": "paper_literal", "n_envs": int(n),
            "torchrl_us": round(ours, 1), "numba_us": round(theirs, 1), "ratio": round(ours / theirs, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=40)
    parser.add_argument("--check", type=int, default=40,
                        help="batches compared with today's (40 x 16 steps: past the 500-step cap)")
    parser.add_argument("--options", default="today,use_buffers,auto_reset,raw")
    parser.add_argument("--against", metavar="COMMIT",
                        help="time one step of today's transforms against COMMIT's instead (see above)")
    parser.add_argument("--vs-numba", action="store_true",
                        help="time one step against the peers' numba env instead (see above)")
    args = parser.parse_args()
    if args.vs_numba:
        print(json.dumps(step_vs_numba()), flush=True)
        return
    if args.against:
        for row in step_against(args.against):
            print(json.dumps(row), flush=True)
        return
    cfg = _config()
    torch.manual_seed(0)
    maps = training_maps(cfg)
    env0 = make_env(cfg, maps, seed=0)
    trainer = make_trainer(cfg, env0)
    policy, frames = trainer.collect_policy, trainer.frames_per_batch
    names = args.options.split(",")

    reference = list(_batches("today", cfg, maps, policy, frames, args.check))
    dones = int(sum(b[("next", "done")].sum() for b in reference))  # the check spans resets
    equal, errors = {}, {}
    for name in names:
        try:
            equal[name] = _equal(reference, _batches(name, cfg, maps, policy, frames, args.check))
        except Exception as err:  # noqa: BLE001  (an option TorchRL refuses is a result)
            errors[name] = f"{type(err).__name__}: {err}"[:300]
    names = [n for n in names if n not in errors]

    its, resolved = {}, {}
    for name in names:
        its[name], collector = make_option(name, cfg, maps, policy, frames)
        resolved[name] = None if collector is None else collector._use_buffers
    times: dict[str, list[float]] = {n: [] for n in names}
    for r in range(args.batches + 3):  # 3 warm-up rounds
        for name in names:
            start = time.perf_counter()
            next(its[name])
            if r >= 3:
                times[name].append((time.perf_counter() - start) * 1e3)
    today = statistics.median(times["today"]) if "today" in times else None
    for name in args.options.split(","):
        row = {"bench": "collection_options", "case": name, "frames_per_batch": frames}
        if name in errors:
            row["error"] = errors[name]
        else:
            med = statistics.median(times[name])
            row.update(ms_per_batch=round(med, 2), ratio_to_today=round(med / today, 3) if today else None,
                       frames_per_s=round(frames / med * 1e3), equal_to_today=all(equal[name].values()),
                       equal_keys=equal[name], batches=args.batches,
                       check_batches=args.check, check_dones=dones)
            if resolved.get(name) is not None:
                row["use_buffers_resolved"] = bool(resolved[name])
        print(json.dumps(row), flush=True)
    print(json.dumps(step_share(cfg, maps, policy)), flush=True)


if __name__ == "__main__":
    main()
