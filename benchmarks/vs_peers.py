"""This project's PPO against stable-baselines3's, back to back in one process, per task.

Both trainers step the same env: ``CleaningEnv`` under the variant's transforms, built by
the pipeline from one config. SB3 reaches it through ``components.peers.CleaningVecEnv``
(one batched call a step); ``SB3_ENVS`` lists the ways it may reach it and its best run
counts ("SB3's best"). Both use the task's PPO settings from that config (frames a batch
and envs, so SB3's ``n_steps``; minibatch, epochs, lr, gamma, GAE lambda, clip, entropy
and value coefficients, grad norm) and the same networks. Tasks (``TASKS``, ``--tasks``):

- ``empty5x5``: the paper's ``variant=all``, with its ES hold and MLflow logging on our
  side (SB3 learns from every transition: it has no elite set); 8192 frames a batch from
  512 envs x 16 steps, minibatch 4096, 2 epochs, lr 3e-3, MLP 2x64 relu, and a greedy
  check of the policy after every update; solved = a greedy episode cleans the map within
  26 steps. SB3's ``PPO`` with ``"MlpPolicy"``.
- ``cleaner``: the learned-cleaner recipe ``+experiment=cleaner`` (generated rooms 8-24
  tiles a side, random starts, ``variant=cleaner``'s observations and mask of legal moves;
  1024 envs x 16 steps, minibatch 4096, 2 epochs, lr 1e-4; the ``MoveScorer`` actor over a
  masked categorical and an MLP 128x128 relu critic) without its warm start
  (``train.warm_start=null``) and with the actor learning from the first batch
  (``algo.config.critic_warmup=0``), through the main job's ``train`` (MLflow logging and
  checkpoints included). The peer is sb3-contrib's ``MaskablePPO`` reading the env's own
  ``action_mask`` (``NumpyBatchedEnv(mask_key=...)``), its logits from the same
  ``MoveScorer`` (``components.peers.logits_policy.LogitsNetPolicy``), its critic SB3's
  MLP 128x128 relu, both at torch's default initialisation. There is no "solved" here:
  only the frames/s runs (``seconds_to_solve`` / ``frames_to_solve`` and the solve ratio
  are null).

Per seed: for a task with a target, a run until solved (time and frames to solve); then a
fixed budget without checks (end-to-end frames/s). One JSON line per run, then one
summary line per task with the medians and the ratios ``solve_time_vs_sb3_best`` (target
<= 0.8) and ``frames_per_s_vs_sb3_best`` (target >= 1.25). The seeds alternate trainers,
so load from other jobs falls on both alike. Needs the extra ``peers``
(``pip install -e '.[peers]'``: stable-baselines3, and sb3-contrib for ``cleaner``).

``--tasks`` runs both by default. ``cleaner`` adds about 3 minutes for 3 seeds on 2 cores
(500k frames a run at about 20k frames/s either side, plus a warm-up and building 256
rooms a run); ``empty5x5`` takes up to 2 minutes a solve run. ``--tiny`` makes every run
a few batches (``cleaner``: 64 envs, 1024 frames a batch), a smoke test that gives no figures.

Usage: ``python benchmarks/vs_peers.py [--tasks empty5x5 cleaner] [--seeds 0 1 2] [--tiny]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from hydra.utils import instantiate  # noqa: E402
from omegaconf import DictConfig  # noqa: E402
from tensordict.nn import TensorDictModule  # noqa: E402

from components.training.greedy_eval import greedy_episodes  # noqa: E402
from pipeline.builders import make_env, training_maps  # noqa: E402
from pipeline.train import greedy_cap, train  # noqa: E402

CONF = Path(__file__).resolve().parents[1] / "pipeline" / "conf"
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
    """

    overrides: tuple[str, ...]
    target_steps: int | None
    solve_frames: int
    steady_frames: int
    tiny: tuple[str, ...] = ()
    tiny_frames: int = 16384
    masked: bool = False


#: The tasks. ``cleaner`` is the learned-cleaner recipe without its warm start, the actor learning at once.
TASKS: dict[str, Task] = {
    # The literal reading (empty5x5, fixed start, raw DNUT offset): what the peers' envs reproduce.
    "empty5x5": Task(("+experiment=paper_literal", f"train.max_seconds={MAX_SECONDS}"),
                     target_steps=26, solve_frames=1_000_000, steady_frames=400_000),
    "cleaner": Task(("+experiment=cleaner", "train.warm_start=null", "algo.config.critic_warmup=0"),
                    target_steps=None, solve_frames=0, steady_frames=500_000,
                    tiny=("env.n_envs=64", "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512",
                          "env.generator_bank=16"),
                    tiny_frames=3072, masked=True),
}
#: How SB3 reaches the env (config overrides); its best of these counts. One today: the
#: variant's TorchRL transform stack, which this project's trainer steps too.
SB3_ENVS = {"transforms": []}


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


def _sb3_model(cfg: DictConfig, seed: int, masked: bool):
    """SB3's ``PPO`` with an MLP, or (``masked``) sb3-contrib's ``MaskablePPO`` with the
    config's actor network for the logits and an MLP critic of its ``critic_hidden``."""
    from components.peers.numpy_batched import NumpyBatchedEnv
    from components.peers.sb3_vec_env import CleaningVecEnv

    torch.manual_seed(seed)
    maps = training_maps(cfg)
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
    venv = CleaningVecEnv(NumpyBatchedEnv(make_env(cfg, maps, seed=seed), mask_key=mask_key))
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


def _greedy_callback(cfg: DictConfig, maps: list, model, target: float, start: list[float]):
    """A greedy check after every update: SB3 calls ``_on_rollout_start`` right after each one."""
    from stable_baselines3.common.callbacks import BaseCallback

    eval_env = make_env(cfg, maps, n_envs=1, seed=int(cfg.seed) + 1)
    policy = TensorDictModule(lambda obs: model.policy._predict(obs, deterministic=True),
                              in_keys=["observation"], out_keys=["action"])
    cap = greedy_cap(cfg, maps)

    class GreedyCheck(BaseCallback):
        solved: tuple[float, int] | None = None

        def _on_rollout_start(self) -> None:
            if self.num_timesteps == 0:
                return
            at = time.perf_counter() - start[0]  # as ours: the time the update ended
            with torch.no_grad():
                result = greedy_episodes(eval_env, policy, cap)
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
        model, maps = _sb3_model(cfg, seed, p.task.masked)
        start = [0.0]
        callback = _greedy_callback(cfg, maps, model, float(cfg.train.target_steps), start) if mode == "solve" else None
        start[0] = time.perf_counter()
        model.learn(total_timesteps=frames, callback=callback)
        wall = time.perf_counter() - start[0]
        solved = callback.solved if callback is not None else None
        out[mode] = (solved[0] if solved else None, solved[1] if solved else None, model.num_timesteps / wall)
    return {"trainer": "sb3", "env": env_kind, "algo": "MaskablePPO" if p.task.masked else "PPO", **_row(out)}


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows]
    return statistics.median(values) if values and all(v is not None for v in values) else None


def summary(task: str, rows: list[dict]) -> dict:
    """Medians per trainer (and SB3 env), SB3's best of its envs, and our ratios to it.

    A task without solve runs (every ``seconds_to_solve`` None) has None for the solve
    medians, SB3's best time and ``solve_time_vs_sb3_best``; frames/s count alike.
    """
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(f"{r['trainer']}/{r['env']}", []).append(r)
    if "this/default" not in groups or len(groups) < 2:
        raise ValueError(f"rows: expected runs of this project's trainer and of SB3, got {sorted(groups)}")
    med = {name: {k: _median(g, k) for k in ("seconds_to_solve", "frames_to_solve", "frames_per_s")}
           for name, g in groups.items()}
    ours = med.pop("this/default")
    best_time = min((m["seconds_to_solve"] for m in med.values() if m["seconds_to_solve"] is not None), default=None)
    best_fps = max((m["frames_per_s"] for m in med.values() if m["frames_per_s"] is not None), default=None)
    ratio: Callable[[float | None, float | None], float | None] = (
        lambda a, b: None if a is None or b is None else round(a / b, 3))
    algos = sorted({r["algo"] for r in rows if r["trainer"] == "sb3" and "algo" in r})
    return {"bench": "vs_peers", "task": task, "seeds": len(groups["this/default"]), "this": ours,
            **{f"sb3_{name.split('/')[1]}": m for name, m in med.items()}, "sb3_algo": "/".join(algos) or None,
            "sb3_best_seconds_to_solve": best_time, "sb3_best_frames_per_s": best_fps,
            "solve_time_vs_sb3_best": ratio(ours["seconds_to_solve"], best_time),
            "frames_per_s_vs_sb3_best": ratio(ours["frames_per_s"], best_fps)}


def warm_up(tmp: Path, p: Plan) -> None:
    """Compile the numba kernels and load every module before anything is timed: one batch a run."""
    batch = int(_config(tmp, 0, p.overrides).algo.config.frames_per_batch)
    one = Plan(p.task, p.overrides, batch, batch)
    run_ours(tmp, 0, one)
    for kind in SB3_ENVS:
        run_sb3(tmp, 0, one, kind)


def _peers_missing(tasks: list[str]) -> str | None:
    """What of the extra ``peers`` the tasks need and is not installed (None: all there)."""
    needed = ["stable_baselines3"] + (["sb3_contrib"] if any(TASKS[t].masked for t in tasks) else [])
    for module in needed:
        try:
            __import__(module)
        except ImportError:
            return module.replace("_", "-")
    return None


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--tiny", action="store_true", help="a few batches per run (a smoke test, no figures)")
    args = parser.parse_args(argv)
    missing = _peers_missing(args.tasks)
    if missing is not None:
        parser.exit(2, f"vs_peers: expected {missing}, got none: pip install -e '.[peers]'\n")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for task in args.tasks:
            p = plan(TASKS[task], args.tiny)
            warm_up(tmp, p)
            rows = []
            for seed in args.seeds:
                runs = [lambda: run_ours(tmp, seed, p)]
                runs += [lambda k=kind: run_sb3(tmp, seed, p, k) for kind in SB3_ENVS]
                for run in runs if seed % 2 == 0 else runs[::-1]:
                    row = {"bench": "vs_peers", "task": task, "seed": seed, **run()}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
            print(json.dumps(summary(task, rows)), flush=True)


if __name__ == "__main__":
    main()
