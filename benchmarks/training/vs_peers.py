"""This project's PPO against the best peers a skilled user would write, interleaved, per task.

The peers (``STACKS``; a task runs those of its ``Task.stacks``):

- ``this``: this project's trainer through the main job's own ``train`` (``CleaningEnv``
  under the variant's TorchRL transforms, MLflow logging included).
- ``sb3``: SB3 on that same env, reached through ``components.peers.CleaningVecEnv`` (one
  batched call a step): the peer pays for our env's per-step cost. Row ``sb3/transforms``.
- ``sb3-numba``: SB3 on the peers' own batched numba env (``benchmarks/peers/env.py``, an SB3
  ``VecEnv`` in ``benchmarks/peers/sb3.py``), which takes nothing from ``components/`` but the
  loaded map and equals ``CleaningEnv`` under ``variant=all`` step for step
  (``tests/benchmarks/test_peer_env.py``). Row ``sb3/numba``.
- ``cleanrl``: a CleanRL-style single-file PPO in plain torch on that env
  (``benchmarks/peers/cleanrl.py``), its greedy check on plain tensors. Row ``cleanrl/numba``.
- ``cleanrl-es``: the same with the paper's elite set (it learns only from finished
  episodes). Row ``cleanrl-es/numba``.

Every trainer uses the task's PPO settings from one config (frames a batch and envs, so SB3's
``n_steps``; minibatch, epochs, lr, gamma, GAE lambda, clip, entropy and value coefficients,
grad norm) and the same networks. Tasks (``TASKS``, ``--tasks``):

- ``empty5x5``: the paper's ``variant=all`` read literally (``+experiment=paper_literal``:
  one empty 5x5, fixed start, the raw DNUT offset), with its ES hold and MLflow logging on our
  side (SB3 learns from every transition: it has no elite set); 8192 frames a batch from
  512 envs x 16 steps, minibatch 4096, 2 epochs, lr 3e-3, MLP 2x64 relu, and a greedy
  check of the policy after every update; solved = a greedy episode cleans the map within
  26 steps. SB3's ``PPO`` with ``"MlpPolicy"``. All five stacks.
- ``cleaner``: the learned-cleaner recipe ``+experiment=cleaner`` (generated rooms 8-24
  tiles a side, random starts, ``variant=cleaner``'s observations and mask of legal moves;
  1024 envs x 16 steps, minibatch 4096, 2 epochs, lr 1e-4; the ``MoveScorer`` actor over a
  masked categorical and an MLP 128x128 relu critic) without its warm start
  (``train.warm_start=null``) and with the actor learning from the first batch
  (``algo.config.critic_warmup=0``), through the main job's ``train`` (MLflow logging and
  checkpoints included). The peer (``sb3`` only: the peers' env is ``variant=all`` on one map)
  is sb3-contrib's ``MaskablePPO`` reading the env's own ``action_mask``
  (``NumpyBatchedEnv(mask_key=...)``), its logits from the same ``MoveScorer``
  (``components.peers.logits_policy.LogitsNetPolicy``), its critic SB3's MLP 128x128 relu,
  both at torch's default initialisation. There is no "solved" here: only the frames/s runs
  (``seconds_to_solve`` / ``frames_to_solve`` and the solve ratio are null).

Every run is a fresh process (``--one``, internal), which first warms up (one batch of the
same stack: numba kernels, imports) and then times: for a task with a target, a run until
solved (time and frames to solve); then a fixed budget without checks (end-to-end
frames/s). The stacks run interleaved, in ``Task.stacks`` order for an even seed and in
reverse for an odd one, so load from other jobs falls on all alike. One JSON line per run
(``stack``, ``trainer``, ``env``, ``algo``, ``solved``, ``seconds_to_solve``,
``frames_to_solve``, ``frames_per_s``), then one summary line per task: the medians per
stack, ``peers`` (every peer's medians), the fastest peer (``best_peer_solve``,
``best_peer_frames_per_s``; its figures ``sb3_best_seconds_to_solve`` and
``sb3_best_frames_per_s``, names kept from when SB3 was the only peer) and our ratios to it,
``solve_time_vs_sb3_best`` (target <= 0.8) and ``frames_per_s_vs_sb3_best`` (target >= 1.25).
Needs the extra ``peers`` (``pip install -e '.[peers]'``: stable-baselines3, and sb3-contrib
for ``cleaner``).

``--tasks`` runs both by default. ``empty5x5`` takes up to 2 minutes a solve run (5 stacks,
plus about 10 s of start-up and warm-up a process); ``cleaner`` adds about 3 minutes for 3
seeds on 2 cores (500k frames a run at about 20k frames/s either side, plus a warm-up and
building 256 rooms a run). ``--tiny`` makes every run a few batches (``cleaner``: 64 envs,
1024 frames a batch), a smoke test that gives no figures.

``--against-tree DIR`` also runs the trainer of another copy of this project (e.g. an older
commit: ``git archive COMMIT | tar -x -C DIR``) as the stack ``this-base`` (trainer
``this-base``), right after ``this`` in each seed's order, from that tree's own
``vs_peers.py --one this``: before and after a change in one invocation, under the same
load. It is no peer; the summary gives its medians (``base``), its ratios to the fastest
peer (``base_solve_time_vs_sb3_best``, ``base_frames_per_s_vs_sb3_best``) and ours to it
(``this_vs_base``: the medians' ratios of seconds to solve and of frames/s).

Usage: ``python benchmarks/training/vs_peers.py [--tasks empty5x5 cleaner] [--seeds 0 1 2] [--tiny] [--against-tree DIR]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from omegaconf import DictConfig  # noqa: E402
from tensordict.nn import TensorDictModule  # noqa: E402

from components.training.greedy_eval import greedy_episodes  # noqa: E402
from pipeline.build import make_env  # noqa: E402
from pipeline.settings.load import load_settings  # noqa: E402
from pipeline.train import train  # noqa: E402
from pipeline.train.session import greedy_cap  # noqa: E402

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
#: Both trainers give up solving after this long (the main job's own train.max_seconds cap).
MAX_SECONDS = 120.0


@dataclass(frozen=True)
class Task:
    """One task: the config both trainers run and what is measured on it.

    Args:
        overrides: config overrides of both trainers.
        target_steps: solved = a greedy episode cleans the map within this many steps
            (given to both as ``train.target_steps``); None: no solve runs, frames/s alone.
        solve_frames: the budget of a run until solved.
        steady_frames: the fixed budget of a frames/s run.
        tiny: overrides added under ``--tiny`` (a few batches; no figures).
        tiny_frames: the budget of every run under ``--tiny``.
        masked: the peer masks its policy with the env's ``"action_mask"``
            (sb3-contrib's ``MaskablePPO``), and its logits come from the config's
            ``algo.config.networks`` actor; else SB3's ``PPO`` with ``"MlpPolicy"``.
        stacks: the ``STACKS`` that run it (``"this"`` first), in the order of an even seed.
    """

    overrides: tuple[str, ...]
    target_steps: int | None
    solve_frames: int
    steady_frames: int
    tiny: tuple[str, ...] = ()
    tiny_frames: int = 16384
    masked: bool = False
    stacks: tuple[str, ...] = ("this", "sb3")


#: The tasks. ``cleaner`` is the learned-cleaner recipe without its warm start, the actor learning at once.
TASKS: dict[str, Task] = {
    # The literal reading (empty5x5, fixed start, raw DNUT offset): what the peers' envs reproduce.
    "empty5x5": Task(("+experiment=paper_literal", f"train.max_seconds={MAX_SECONDS}"),
                     target_steps=26, solve_frames=1_000_000, steady_frames=400_000,
                     stacks=("this", "sb3", "sb3-numba", "cleanrl", "cleanrl-es")),
    "cleaner": Task(("+experiment=cleaner", "train.warm_start=null", "algo.config.critic_warmup=0"),
                    target_steps=None, solve_frames=0, steady_frames=500_000,
                    tiny=("env.n_envs=64", "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512",
                          "env.generator_bank=16"),
                    tiny_frames=3072, masked=True),
}
#: How SB3 reaches the env (config overrides): ``transforms``, the variant's TorchRL transform
#: stack that this project's trainer steps too (through ``components.peers``); ``numba``, the
#: peers' own env (``benchmarks/peers/env.py``).
SB3_ENVS = {"transforms": [], "numba": []}
#: The stack of ``--against-tree``: this project's trainer from another copy of the project.
BASE_STACK = "this-base"
#: Every stack a task may run: ``(trainer, env)``, the row's names (its group in the summary).
STACKS = {"this": ("this", "default"), "sb3": ("sb3", "transforms"), "sb3-numba": ("sb3", "numba"),
          "cleanrl": ("cleanrl", "numba"), "cleanrl-es": ("cleanrl-es", "numba")}


@dataclass(frozen=True)
class Plan:
    """A task as one invocation runs it: its config overrides and frame budgets."""

    task: Task
    overrides: list[str]
    solve_frames: int
    steady_frames: int

    @property
    def modes(self) -> tuple[str, ...]:
        return ("solve", "steady") if self.task.target_steps is not None else ("steady",)


def plan(task: Task, tiny: bool) -> Plan:
    """``task`` in full, or as the few batches of ``--tiny``."""
    overrides = [*task.overrides, *([] if task.target_steps is None else [f"train.target_steps={task.target_steps}"])]
    if tiny:
        return Plan(task, [*overrides, *task.tiny], task.tiny_frames, task.tiny_frames)
    return Plan(task, overrides, task.solve_frames, task.steady_frames)


def _config(tmp: Path, seed: int, overrides: list[str]) -> DictConfig:
    base = [f"seed={seed}", "train.progress=false", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"train.checkpoint_dir={tmp}/ckpt"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return compose("config", overrides=base + overrides)


def run_ours(tmp: Path, seed: int, p: Plan) -> dict:
    """This project's trainer through the main job's own ``train`` (MLflow logging included)."""
    extra = {"solve": ["train.eval_every=1", f"train.frames={p.solve_frames}"],
             "steady": ["train.eval_every=0", f"train.frames={p.steady_frames}", "tracking.run_suffix=-s"]}
    out = {}
    for mode in p.modes:
        result = train(_config(tmp, seed, p.overrides + extra[mode]))
        result["tracker"].finish()
        s = result["summary"]
        out[mode] = (s["solved_at_s"], s["solved_at_frames"], s["frames"] / s["wall_s"])
    return {"trainer": "this", "env": "default", **_row(out)}


def _row(out: dict) -> dict:
    """``solved`` and the solve figures are None for a task without a target (no solve run)."""
    if "solve" not in out:
        return {"solved": None, "seconds_to_solve": None, "frames_to_solve": None,
                "frames_per_s": round(out["steady"][2], 1)}
    seconds, frames, _ = out["solve"]
    return {"solved": seconds is not None, "seconds_to_solve": None if seconds is None else round(seconds, 2),
            "frames_to_solve": frames, "frames_per_s": round(out["steady"][2], 1)}


def peer_env(cfg: DictConfig, maps: list, *, n_envs: int | None = None, seed: int = 0):
    """The peers' own numba env (``benchmarks/peers/env.py``) with the task's settings: one map,
    ``variant=all``, the config's rewards, cap, start, shaping base and DNUT encoding."""
    from benchmarks.peers.env import PeerCleaningEnv

    if cfg.variant.name != "all" or len(maps) != 1 or str(cfg.dnut.metric) != "path":
        raise ValueError(f"peer env: expected variant=all on one map with dnut.metric=path, got "
                         f"variant={cfg.variant.name}, {len(maps)} maps, dnut.metric={cfg.dnut.metric}")
    r = cfg.env.rewards
    return PeerCleaningEnv.from_map(maps[0], int(cfg.env.n_envs) if n_envs is None else n_envs,
                                    max_steps=int(cfg.env.max_steps), start_mode=str(cfg.env.start),
                                    rewards=(float(r.dirty), float(r.clean), float(r.obstacle), float(r.per_turn)),
                                    shaping_base=float(cfg.shaping.base), encoding=str(cfg.dnut.encoding),
                                    block_corner_cutting=bool(cfg.env.block_corner_cutting),
                                    streak_source=str(cfg.shaping.get("streak_source", "reward")), seed=seed)


def _sb3_model(cfg: DictConfig, seed: int, masked: bool, env_kind: str = "transforms"):
    """SB3's ``PPO`` with an MLP, or (``masked``) sb3-contrib's ``MaskablePPO`` with the
    config's actor network for the logits and an MLP critic of its ``critic_hidden``; on the
    project's env (``env_kind="transforms"``) or the peers' own (``"numba"``)."""
    from components.peers.numpy_batched import NumpyBatchedEnv
    from components.peers.sb3_vec_env import CleaningVecEnv

    torch.manual_seed(seed)
    maps = load_settings(cfg).maps
    p = cfg.algo.config
    if masked:
        from sb3_contrib import MaskablePPO

        from components.peers.logits_policy import LogitsNetPolicy

        networks = instantiate(p.networks)
        algo, policy = MaskablePPO, LogitsNetPolicy
        # The scorer of the actor this project builds (same settings, default init), without its distribution.
        policy_kwargs = {"net_arch": {"pi": [], "vf": list(networks.critic_hidden)}, "activation_fn": torch.nn.ReLU,
                         "ortho_init": False, "logits_net": lambda obs_dim: networks.actor(obs_dim, None)[0].module}
        mask_key = "action_mask"
    else:
        from stable_baselines3 import PPO

        algo, policy = PPO, "MlpPolicy"
        policy_kwargs = {"net_arch": list(p.hidden), "activation_fn": torch.nn.ReLU}
        mask_key = None
    if env_kind == "numba":
        from benchmarks.peers.sb3 import PeerVecEnv

        venv = PeerVecEnv(peer_env(cfg, maps, seed=seed))
    else:
        venv = CleaningVecEnv(NumpyBatchedEnv(make_env(load_settings(cfg), maps, seed=seed), mask_key=mask_key))
    n_envs = int(cfg.env.n_envs)
    if int(p.frames_per_batch) % n_envs:
        raise ValueError(f"algo.config.frames_per_batch: expected a multiple of env.n_envs={n_envs} "
                         f"(SB3's n_steps), got {p.frames_per_batch}")
    model = algo(policy, venv, n_steps=int(p.frames_per_batch) // n_envs, batch_size=int(p.minibatch_size),
                 n_epochs=int(p.epochs), learning_rate=float(p.lr), gamma=float(p.gamma), gae_lambda=float(p.lmbda),
                 clip_range=float(p.clip_epsilon), ent_coef=float(p.entropy_coeff), vf_coef=float(p.critic_coeff),
                 max_grad_norm=float(p.max_grad_norm), device="cpu", seed=seed, verbose=0,
                 policy_kwargs=policy_kwargs)
    return model, maps


def _greedy_callback(cfg: DictConfig, maps: list, model, target: float, start: list[float],
                     env_kind: str = "transforms"):
    """A greedy check after every update: SB3 calls ``_on_rollout_start`` right after each one.
    On the peers' env (``env_kind="numba"``) it plays a one-row peer env with plain tensors."""
    from stable_baselines3.common.callbacks import BaseCallback

    cap = greedy_cap(load_settings(cfg))
    if env_kind == "numba":
        from benchmarks.peers.env import greedy_check

        one = peer_env(cfg, maps, n_envs=1, seed=int(cfg.seed) + 1)

        def check() -> dict:
            cleaned, steps = greedy_check(one, lambda o: model.policy._predict(torch.from_numpy(o), True), cap)
            return {"cleaned_all": float(cleaned), "steps": steps}
    else:
        eval_env = make_env(cfg, maps, n_envs=1, seed=int(cfg.seed) + 1)
        policy = TensorDictModule(lambda obs: model.policy._predict(obs, deterministic=True),
                                  in_keys=["observation"], out_keys=["action"])

        def check() -> dict:
            return greedy_episodes(eval_env, policy, cap)

    class GreedyCheck(BaseCallback):
        solved: tuple[float, int] | None = None

        def _on_rollout_start(self) -> None:
            if self.num_timesteps == 0:
                return
            at = time.perf_counter() - start[0]  # as ours: the time the update ended
            with torch.no_grad():
                result = check()
            if result["cleaned_all"] == 1.0 and result["steps"] <= target:
                self.solved = (at, self.num_timesteps)

        def _on_step(self) -> bool:
            return self.solved is None and time.perf_counter() - start[0] < MAX_SECONDS

    return GreedyCheck()


def run_sb3(tmp: Path, seed: int, p: Plan, env_kind: str) -> dict:
    """SB3 (``MaskablePPO`` for a masked task) with the same settings on the same env."""
    out = {}
    for mode in p.modes:
        frames = p.solve_frames if mode == "solve" else p.steady_frames
        cfg = _config(tmp, seed, p.overrides + SB3_ENVS[env_kind])
        model, maps = _sb3_model(cfg, seed, p.task.masked, env_kind)
        start = [0.0]
        callback = (_greedy_callback(cfg, maps, model, float(cfg.train.target_steps), start, env_kind)
                    if mode == "solve" else None)
        start[0] = time.perf_counter()
        model.learn(total_timesteps=frames, callback=callback)
        wall = time.perf_counter() - start[0]
        solved = callback.solved if callback is not None else None
        out[mode] = (solved[0] if solved else None, solved[1] if solved else None, model.num_timesteps / wall)
    return {"trainer": "sb3", "env": env_kind, "algo": "MaskablePPO" if p.task.masked else "PPO", **_row(out)}


def run_cleanrl(tmp: Path, seed: int, p: Plan, elite: bool) -> dict:
    """The CleanRL-style PPO (``benchmarks/peers/cleanrl.py``) on the peers' env; ``elite``: with ES."""
    from benchmarks.peers.cleanrl import PPOSettings, train as train_cleanrl

    out = {}
    for mode in p.modes:
        cfg = _config(tmp, seed, p.overrides)
        maps = training_maps(cfg)
        c = cfg.algo.config
        if str(c.activation) != "relu":
            raise ValueError(f"cleanrl: expected algo.config.activation=relu, got {c.activation}")
        settings = PPOSettings(int(c.frames_per_batch), int(c.minibatch_size), int(c.epochs), float(c.lr),
                               float(c.gamma), float(c.lmbda), float(c.clip_epsilon), float(c.entropy_coeff),
                               float(c.critic_coeff), float(c.max_grad_norm), tuple(int(h) for h in c.hidden))
        solve = mode == "solve"
        result = train_cleanrl(peer_env(cfg, maps, seed=seed),
                               peer_env(cfg, maps, n_envs=1, seed=seed + 1) if solve else None, settings,
                               frames=p.solve_frames if solve else p.steady_frames, seed=seed, elite=elite,
                               target_steps=float(cfg.train.target_steps) if solve else None,
                               greedy_cap=greedy_cap(cfg, maps), max_seconds=MAX_SECONDS)
        out[mode] = (result["solved_at_s"], result["solved_at_frames"], result["frames"] / result["wall_s"])
    return {"trainer": "cleanrl-es" if elite else "cleanrl", "env": "numba", "algo": "PPO", **_row(out)}


def run_stack(tmp: Path, seed: int, p: Plan, stack: str) -> dict:
    """One run of ``stack`` (a name of ``STACKS``), its row with the stack's name."""
    if stack == "this":
        row = run_ours(tmp, seed, p)
    elif stack in ("cleanrl", "cleanrl-es"):
        row = run_cleanrl(tmp, seed, p, elite=stack == "cleanrl-es")
    else:
        row = run_sb3(tmp, seed, p, STACKS[stack][1])
    return {"stack": stack, **row}


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows]
    return statistics.median(values) if values and all(v is not None for v in values) else None


def summary(task: str, rows: list[dict]) -> dict:
    """Medians per stack (trainer and env), the fastest peer's, and our ratios to it.

    Peers are every stack but ours: SB3 on each of its envs and the CleanRL-style PPO with and
    without ES. ``sb3_best_seconds_to_solve`` / ``sb3_best_frames_per_s`` (names kept from when
    SB3 was the only peer) and the two ratios hold the fastest peer's figure, whichever it is;
    ``best_peer_solve`` / ``best_peer_frames_per_s`` name it, ``peers`` gives every peer's medians
    (SB3's also as ``sb3_<env>``, the others as ``<trainer>_<env>``). A task without solve runs
    (every ``seconds_to_solve`` None) has None for the solve medians, the best time and
    ``solve_time_vs_sb3_best``; frames/s count alike.
    """
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(f"{r['trainer']}/{r['env']}", []).append(r)
    base_rows = groups.pop(f"{BASE_STACK}/default", None)  # another tree of ours (--against-tree): no peer
    if "this/default" not in groups or len(groups) < 2:
        raise ValueError(f"rows: expected runs of this project's trainer and of a peer, got {sorted(groups)}")
    med = {name: {k: _median(g, k) for k in ("seconds_to_solve", "frames_to_solve", "frames_per_s")}
           for name, g in groups.items()}
    ours = med.pop("this/default")
    timed = {name: m["seconds_to_solve"] for name, m in med.items() if m["seconds_to_solve"] is not None}
    rated = {name: m["frames_per_s"] for name, m in med.items() if m["frames_per_s"] is not None}
    best_solve = min(timed, key=timed.get) if timed else None
    best_rate = max(rated, key=rated.get) if rated else None
    best_time = timed[best_solve] if best_solve else None
    best_fps = rated[best_rate] if best_rate else None
    ratio: Callable[[float | None, float | None], float | None] = (
        lambda a, b: None if a is None or b is None else round(a / b, 3))
    algos = sorted({r["algo"] for r in rows if r["trainer"] == "sb3" and "algo" in r})
    out = {"bench": "vs_peers", "task": task, "seeds": len(groups["this/default"]), "this": ours,
           **{name.replace("/", "_"): m for name, m in med.items()}, "sb3_algo": "/".join(algos) or None,
           "peers": med, "best_peer_solve": best_solve, "best_peer_frames_per_s": best_rate,
           "sb3_best_seconds_to_solve": best_time, "sb3_best_frames_per_s": best_fps,
           "solve_time_vs_sb3_best": ratio(ours["seconds_to_solve"], best_time),
           "frames_per_s_vs_sb3_best": ratio(ours["frames_per_s"], best_fps)}
    if base_rows:
        base = {k: _median(base_rows, k) for k in ("seconds_to_solve", "frames_to_solve", "frames_per_s")}
        out.update(base=base, base_solve_time_vs_sb3_best=ratio(base["seconds_to_solve"], best_time),
                   base_frames_per_s_vs_sb3_best=ratio(base["frames_per_s"], best_fps),
                   this_vs_base={"seconds_to_solve": ratio(ours["seconds_to_solve"], base["seconds_to_solve"]),
                                 "frames_per_s": ratio(ours["frames_per_s"], base["frames_per_s"])})
    return out


def warm_up(tmp: Path, p: Plan, stack: str) -> None:
    """Compile the numba kernels and load every module before anything is timed: one batch a mode."""
    batch = int(_config(tmp, 0, p.overrides).algo.config.frames_per_batch)
    run_stack(tmp, 0, Plan(p.task, p.overrides, batch, batch), stack)


def _peers_missing(tasks: list[str]) -> str | None:
    """What of the extra ``peers`` the tasks need and is not installed (None: all there)."""
    needed = ["stable_baselines3"] + (["sb3_contrib"] if any(TASKS[t].masked for t in tasks) else [])
    for module in needed:
        try:
            __import__(module)
        except ImportError:
            return module.replace("_", "-")
    return None


def _one_run(tmp: Path, task: str, stack: str, seed: int, tiny: bool, tree: Path | None = None) -> dict:
    """``stack``'s run on ``task`` in a fresh process (``--one``): warmed up there, then timed.
    ``BASE_STACK`` is ``this`` from the project copy at ``tree``, run by that copy's own script."""
    script = Path(__file__).resolve() if stack != BASE_STACK else tree / "benchmarks" / "vs_peers.py"
    cmd = [sys.executable, str(script), "--one", "this" if stack == BASE_STACK else stack, "--tasks", task,
           "--seeds", str(seed), "--tmp", str(tmp), *(["--tiny"] if tiny else [])]
    env = None if stack != BASE_STACK else {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(tree), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=None if stack != BASE_STACK else tree)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError(f"vs_peers: the {stack} run of {task}, seed {seed}, failed (exit {proc.returncode}):\n"
                           f"{proc.stderr[-3000:]}")
    row = json.loads(lines[-1])
    return {**row, "stack": BASE_STACK, "trainer": BASE_STACK} if stack == BASE_STACK else row


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--tiny", action="store_true", help="a few batches per run (a smoke test, no figures)")
    parser.add_argument("--against-tree", type=Path, default=None,
                        help="another copy of this project whose trainer runs too, as the stack this-base")
    parser.add_argument("--one", choices=list(STACKS), help=argparse.SUPPRESS)  # a child's one run
    parser.add_argument("--tmp", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    missing = _peers_missing(args.tasks)
    if missing is not None:
        parser.exit(2, f"vs_peers: expected {missing}, got none: pip install -e '.[peers]'\n")
    if args.one is not None:  # the child: one task, one seed, one stack
        tmp, p = Path(args.tmp), plan(TASKS[args.tasks[0]], args.tiny)
        warm_up(tmp, p, args.one)
        print(json.dumps(run_stack(tmp, args.seeds[0], p, args.one)), flush=True)
        return
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for task in args.tasks:
            stacks = list(TASKS[task].stacks)
            if args.against_tree is not None:
                stacks.insert(1, BASE_STACK)
            rows = []
            for seed in args.seeds:
                for stack in stacks if seed % 2 == 0 else stacks[::-1]:
                    row = {"bench": "vs_peers", "task": task, "seed": seed,
                           **_one_run(tmp, task, stack, seed, args.tiny, args.against_tree)}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
            print(json.dumps(summary(task, rows)), flush=True)


if __name__ == "__main__":
    main()
