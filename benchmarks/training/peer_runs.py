"""The peers' runs of ``vs_peers.py``: SB3 (on our env or the peers' numba env) and the CleanRL-style PPO.

Each is built the way a skilled user of that peer builds it (``benchmarks/peers/``), with the
task's PPO settings from the same config as ours, and reports the same row.
"""

from __future__ import annotations

import time
from pathlib import Path

import torch
from hydra.utils import instantiate
from omegaconf import DictConfig
from tensordict.nn import TensorDictModule

from benchmarks.training.peer_tasks import MAX_SECONDS, SB3_ENVS, Plan, config, row
from components.training.greedy.reference import greedy_episodes
from pipeline.build import make_env
from pipeline.settings.load import load_settings
from pipeline.train.session import greedy_cap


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


def sb3_model(cfg: DictConfig, seed: int, masked: bool, env_kind: str = "transforms"):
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


def greedy_callback(cfg: DictConfig, maps: list, model, target: float, start: list[float],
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
        eval_env = make_env(load_settings(cfg), maps, n_envs=1, seed=int(cfg.seed) + 1)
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
        cfg = config(tmp, seed, p.overrides + SB3_ENVS[env_kind])
        model, maps = sb3_model(cfg, seed, p.task.masked, env_kind)
        start = [0.0]
        callback = (greedy_callback(cfg, maps, model, float(cfg.train.target_steps), start, env_kind)
                    if mode == "solve" else None)
        start[0] = time.perf_counter()
        model.learn(total_timesteps=frames, callback=callback)
        wall = time.perf_counter() - start[0]
        solved = callback.solved if callback is not None else None
        out[mode] = (solved[0] if solved else None, solved[1] if solved else None, model.num_timesteps / wall)
    return {"trainer": "sb3", "env": env_kind, "algo": "MaskablePPO" if p.task.masked else "PPO", **row(out)}


def run_cleanrl(tmp: Path, seed: int, p: Plan, elite: bool) -> dict:
    """The CleanRL-style PPO (``benchmarks/peers/cleanrl.py``) on the peers' env; ``elite``: with ES."""
    from benchmarks.peers.cleanrl import PPOSettings, train as train_cleanrl

    out = {}
    for mode in p.modes:
        cfg = config(tmp, seed, p.overrides)
        checked = load_settings(cfg)
        maps = checked.maps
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
                               greedy_cap=greedy_cap(checked), max_seconds=MAX_SECONDS)
        out[mode] = (result["solved_at_s"], result["solved_at_frames"], result["frames"] / result["wall_s"])
    return {"trainer": "cleanrl-es" if elite else "cleanrl", "env": "numba", "algo": "PPO", **row(out)}
