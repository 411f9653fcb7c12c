"""This project's PPO against stable-baselines3's, back to back in one process, on one task.

Both trainers step the same env: ``CleaningEnv`` under the variant's transforms, built by
the pipeline from one config. SB3 reaches it through ``components.peers.CleaningVecEnv``
(one batched call a step); ``SB3_ENVS`` lists the ways it may reach it and its best run
counts ("SB3's best"). SB3 learns from every transition (it has no elite set); ours
runs the main job's ``variant=all`` with its ES hold and MLflow logging. Both use this project's PPO
settings (8192 frames a batch from 512 envs x 16 steps, minibatch 4096, 2 epochs,
lr 3e-3, MLP 2x64 relu, entropy 0.01, value 0.5, grad norm 1.0) and a greedy check of the
policy after every update; solved = a greedy episode cleans the map within 26 steps.

Per seed: a run until solved (time and frames to solve), then a fixed budget without
checks (end-to-end frames/s). One JSON line per run, then one summary line per task with
the medians and the ratios ``solve_time_vs_sb3_best`` (target <= 0.8) and
``frames_per_s_vs_sb3_best`` (target >= 1.25). The seeds alternate trainers, so load from
other jobs falls on both alike. Needs the extra ``peers`` (``pip install -e '.[peers]'``).

Usage: ``python benchmarks/vs_peers.py [--seeds 0 1 2] [--tiny]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import components  # noqa: E402,F401  (before torch: the OpenMP wait policy)
import torch  # noqa: E402
from hydra import compose, initialize_config_dir  # noqa: E402
from omegaconf import DictConfig  # noqa: E402
from tensordict.nn import TensorDictModule  # noqa: E402

from components.training.greedy_eval import greedy_episodes  # noqa: E402
from pipeline.builders import make_env, training_maps  # noqa: E402
from pipeline.train import greedy_cap, train  # noqa: E402

CONF = Path(__file__).resolve().parents[1] / "pipeline" / "conf"
#: Tasks: config overrides. The learned-cleaner recipe joins here once it exists.
TASKS: dict[str, list[str]] = {"empty5x5": ["env.map=empty5x5"]}
#: How SB3 reaches the env (config overrides); its best of these counts. One today: the
#: variant's TorchRL transform stack, which this project's trainer steps too.
SB3_ENVS = {"transforms": []}
#: Both trainers give up solving after this long (the main job's own train.max_seconds cap).
MAX_SECONDS = 120.0


def _config(tmp: Path, seed: int, overrides: list[str]) -> DictConfig:
    base = [f"seed={seed}", "train.progress=false", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"train.checkpoint_dir={tmp}/ckpt", f"train.max_seconds={MAX_SECONDS}", "train.target_steps=26"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return compose("config", overrides=base + overrides)


def run_ours(tmp: Path, seed: int, task: list[str], solve_frames: int, steady_frames: int) -> dict:
    """This project's trainer through the main job's own ``train`` (MLflow logging included)."""
    out = {}
    for mode, extra in (("solve", ["train.eval_every=1", f"train.frames={solve_frames}"]),
                        ("steady", ["train.eval_every=0", f"train.frames={steady_frames}", "tracking.run_suffix=-s"])):
        result = train(_config(tmp, seed, task + extra))
        result["tracker"].finish()
        s = result["summary"]
        out[mode] = (s["solved_at_s"], s["solved_at_frames"], s["frames"] / s["wall_s"])
    return {"trainer": "this", "env": "default", **_row(out)}


def _row(out: dict) -> dict:
    seconds, frames, _ = out["solve"]
    return {"solved": seconds is not None, "seconds_to_solve": None if seconds is None else round(seconds, 2),
            "frames_to_solve": frames, "frames_per_s": round(out["steady"][2], 1)}


def _sb3_model(cfg: DictConfig, seed: int):
    from stable_baselines3 import PPO

    from components.peers.numpy_batched import NumpyBatchedEnv
    from components.peers.sb3_vec_env import CleaningVecEnv

    torch.manual_seed(seed)
    maps = training_maps(cfg)
    venv = CleaningVecEnv(NumpyBatchedEnv(make_env(cfg, maps, seed=seed)))
    p = cfg.algo.config
    n_envs = int(cfg.env.n_envs)
    model = PPO("MlpPolicy", venv, n_steps=int(p.frames_per_batch) // n_envs, batch_size=int(p.minibatch_size),
                n_epochs=int(p.epochs), learning_rate=float(p.lr), gamma=float(p.gamma), gae_lambda=float(p.lmbda),
                clip_range=float(p.clip_epsilon), ent_coef=float(p.entropy_coeff), vf_coef=float(p.critic_coeff),
                max_grad_norm=float(p.max_grad_norm), device="cpu", seed=seed, verbose=0,
                policy_kwargs={"net_arch": list(p.hidden), "activation_fn": torch.nn.ReLU})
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


def run_sb3(tmp: Path, seed: int, task: list[str], env_kind: str, solve_frames: int, steady_frames: int) -> dict:
    """SB3 PPO with the same settings on the same env (through ``CleaningVecEnv``)."""
    out = {}
    for mode, frames in (("solve", solve_frames), ("steady", steady_frames)):
        cfg = _config(tmp, seed, task + SB3_ENVS[env_kind])
        model, maps = _sb3_model(cfg, seed)
        start = [0.0]
        callback = _greedy_callback(cfg, maps, model, float(cfg.train.target_steps), start) if mode == "solve" else None
        start[0] = time.perf_counter()
        model.learn(total_timesteps=frames, callback=callback)
        wall = time.perf_counter() - start[0]
        solved = callback.solved if callback is not None else None
        out[mode] = (solved[0] if solved else None, solved[1] if solved else None, model.num_timesteps / wall)
    return {"trainer": "sb3", "env": env_kind, **_row(out)}


def _median(rows: list[dict], key: str) -> float | None:
    values = [r[key] for r in rows]
    return statistics.median(values) if values and all(v is not None for v in values) else None


def summary(task: str, rows: list[dict]) -> dict:
    """Medians per trainer (and SB3 env), SB3's best of its envs, and our ratios to it."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(f"{r['trainer']}/{r['env']}", []).append(r)
    med = {name: {k: _median(g, k) for k in ("seconds_to_solve", "frames_to_solve", "frames_per_s")}
           for name, g in groups.items()}
    ours = med.pop("this/default")
    best_time = min((m["seconds_to_solve"] for m in med.values() if m["seconds_to_solve"] is not None), default=None)
    best_fps = max(m["frames_per_s"] for m in med.values())
    ratio: Callable[[float | None, float | None], float | None] = (
        lambda a, b: None if a is None or b is None else round(a / b, 3))
    return {"bench": "vs_peers", "task": task, "seeds": len(groups["this/default"]), "this": ours,
            **{f"sb3_{name.split('/')[1]}": m for name, m in med.items()},
            "sb3_best_seconds_to_solve": best_time, "sb3_best_frames_per_s": best_fps,
            "solve_time_vs_sb3_best": ratio(ours["seconds_to_solve"], best_time),
            "frames_per_s_vs_sb3_best": ratio(ours["frames_per_s"], best_fps)}


def warm_up(tmp: Path, task: list[str]) -> None:
    """Compile the numba kernels and load every module before anything is timed."""
    run_ours(tmp, 0, task, 8192, 8192)
    for kind in SB3_ENVS:
        run_sb3(tmp, 0, task, kind, 8192, 8192)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS), choices=list(TASKS))
    parser.add_argument("--tiny", action="store_true", help="a few batches per run (a smoke test, no figures)")
    args = parser.parse_args(argv)
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        parser.exit(2, "vs_peers: expected stable-baselines3, got none: pip install -e '.[peers]'\n")
    solve_frames, steady_frames = (16384, 16384) if args.tiny else (1_000_000, 400_000)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        for task in args.tasks:
            warm_up(tmp, TASKS[task])
            rows = []
            for seed in args.seeds:
                runs = [lambda: run_ours(tmp, seed, TASKS[task], solve_frames, steady_frames)]
                runs += [lambda k=kind: run_sb3(tmp, seed, TASKS[task], k, solve_frames, steady_frames)
                         for kind in SB3_ENVS]
                for run in runs if seed % 2 == 0 else runs[::-1]:
                    row = {"bench": "vs_peers", "task": task, "seed": seed, **run()}
                    rows.append(row)
                    print(json.dumps(row), flush=True)
            print(json.dumps(summary(task, rows)), flush=True)


if __name__ == "__main__":
    main()
