"""A CleanRL-style single-file PPO in plain torch on the peers' numba env (``peer_env.py``).

What a CleanRL user would write for ``empty5x5``, with this project's PPO settings
(``PPOSettings``: frames a batch from ``n_envs`` envs, minibatch, epochs, Adam lr, gamma,
GAE lambda, clip, entropy and value coefficients, grad norm, MLPs 2x64 relu for actor and
critic at torch's default initialisation) and its loss as TorchRL's ``ClipPPOLoss`` forms
it: the advantage normalised per minibatch, a smooth-L1 critic loss, one Adam over both
networks, the gradient clipped over both. The values come in one critic pass after the
rollout (a truncated episode bootstraps from its last observation); actions are sampled by
the Gumbel-max rule. A greedy check after every update plays the argmax policy on a
one-row env with plain tensors.

``elite=True`` adds the paper's elite set (ES): each env's transitions wait until its
episode ends; a finished (terminated) episode is learned from whole, a truncated one is
dropped whole, as ``components.training.elite_hold.EliteHold`` does for this project's trainer.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numba
import numpy as np
import torch
from torch import nn

from benchmarks.peers.env import PeerCleaningEnv, greedy_check


@dataclass(frozen=True)
class PPOSettings:
    frames_per_batch: int = 8192
    minibatch_size: int = 4096
    epochs: int = 2
    lr: float = 3e-3
    gamma: float = 0.99
    lmbda: float = 0.95
    clip_epsilon: float = 0.2
    entropy_coeff: float = 0.01
    critic_coeff: float = 0.5
    max_grad_norm: float = 1.0
    hidden: tuple[int, ...] = (64, 64)


def mlp(in_dim: int, out_dim: int, hidden: tuple[int, ...]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for h in hidden:
        layers += [nn.Linear(in_dim, h), nn.ReLU()]
        in_dim = h
    return nn.Sequential(*layers, nn.Linear(in_dim, out_dim))


@numba.njit(cache=True)
def gae(rewards, values, next_values, terminated, done, gamma, lmbda):
    """GAE over time (axis 0) of ``[T, N]`` arrays; ``done`` cuts the trace, ``terminated`` the bootstrap."""
    t_len, n = rewards.shape
    adv = np.zeros((t_len, n), dtype=np.float32)
    for i in range(n):
        last = 0.0
        for t in range(t_len - 1, -1, -1):
            delta = rewards[t, i] + gamma * next_values[t, i] * (1.0 - terminated[t, i]) - values[t, i]
            last = delta + gamma * lmbda * (1.0 - done[t, i]) * last
            adv[t, i] = last
    return adv


class EliteHold:
    """ES: holds each env's transitions until its episode ends; releases the terminated ones."""

    def __init__(self, n_envs: int) -> None:
        self.n = n_envs
        self.episode = torch.zeros(n_envs, dtype=torch.int64)
        self.held: dict[str, torch.Tensor] | None = None

    def __call__(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``batch``: tensors ``[T, N, ...]`` with ``"terminated"`` and ``"truncated"``; returns the
        released transitions as one sequence ``[L, 1, ...]``, episode after episode, each in time order."""
        done = batch["terminated"] | batch["truncated"]
        before = done.long().cumsum(0) - done.long()
        uid = (self.episode + before) * self.n + torch.arange(self.n)
        ended_ok, ended_cut = uid[batch["terminated"]], uid[batch["truncated"] & ~batch["terminated"]]
        self.episode += done.sum(0)
        flat = {k: v.transpose(0, 1).reshape(-1, *v.shape[2:]) for k, v in batch.items()}  # env-major
        flat["uid"] = uid.transpose(0, 1).reshape(-1)
        if self.held is not None:
            flat = {k: torch.cat((self.held[k], v)) for k, v in flat.items()}
        release = torch.isin(flat["uid"], ended_ok)
        keep = ~(release | torch.isin(flat["uid"], ended_cut))
        self.held = {k: v[keep] for k, v in flat.items()}
        order = torch.sort(flat["uid"][release], stable=True).indices
        return {k: v[release][order].unsqueeze(1) for k, v in flat.items() if k != "uid"}


def train(env: PeerCleaningEnv, eval_env: PeerCleaningEnv | None, settings: PPOSettings, *, frames: int,
          seed: int, elite: bool = False, target_steps: float | None = None, greedy_cap: int = 27,
          max_seconds: float | None = None) -> dict:
    """Train until ``frames``, a greedy solve (``eval_env`` and ``target_steps`` given) or ``max_seconds``.

    Returns ``solved_at_s`` and ``solved_at_frames`` (None: not solved), ``frames``, ``wall_s``.
    """
    torch.manual_seed(seed)
    s, n = settings, env.n_envs
    steps = s.frames_per_batch // n
    actor, critic = mlp(env.obs_dim, 8, s.hidden), mlp(env.obs_dim, 1, s.hidden)
    params = [*actor.parameters(), *critic.parameters()]
    optim = torch.optim.Adam(params, lr=s.lr)
    hold = EliteHold(n) if elite else None
    obs_buf = torch.zeros((steps + 1, n, env.obs_dim))
    act_buf = torch.zeros((steps, n), dtype=torch.int64)
    logp_buf, rew_buf = torch.zeros((steps, n)), torch.zeros((steps, n))
    term_buf, trunc_buf = torch.zeros((steps, n), dtype=torch.bool), torch.zeros((steps, n), dtype=torch.bool)
    env.seed(seed)
    obs = torch.from_numpy(env.reset())
    done_frames, solved = 0, None

    def act_greedy(o: np.ndarray) -> torch.Tensor:
        return actor(torch.from_numpy(o)).argmax(-1)

    start = time.perf_counter()
    while done_frames < frames:
        cut_obs: list[tuple[int, torch.Tensor, torch.Tensor]] = []  # (t, rows, last obs) of truncations
        with torch.no_grad():
            for t in range(steps):
                obs_buf[t] = obs
                log_p = torch.log_softmax(actor(obs), -1)
                action = (log_p - torch.empty_like(log_p).exponential_().clamp_(min=1e-30).log_()).argmax(-1)
                act_buf[t] = action
                logp_buf[t] = log_p.gather(-1, action.unsqueeze(-1)).squeeze(-1)
                next_obs, reward, terminated, truncated = env.step(action.numpy())
                rew_buf[t] = torch.from_numpy(reward)
                term_buf[t] = torch.from_numpy(terminated)
                trunc_buf[t] = torch.from_numpy(truncated)
                if hold is None and truncated.any():
                    rows = torch.from_numpy(np.flatnonzero(truncated))
                    cut_obs.append((t, rows, torch.from_numpy(env.terminal_obs[rows.numpy()])))
                obs = torch.from_numpy(next_obs)
            obs_buf[steps] = obs
            if hold is None:
                batch = {"obs": obs_buf[:steps], "action": act_buf, "logp": logp_buf, "reward": rew_buf,
                         "terminated": term_buf, "done": term_buf | trunc_buf}
                values = critic(obs_buf).squeeze(-1)
                next_values = values[1:].clone()
                for t, rows, last in cut_obs:
                    next_values[t, rows] = critic(last).squeeze(-1)
                values = values[:steps]
            else:
                batch = hold({"obs": obs_buf[:steps].clone(), "action": act_buf.clone(), "logp": logp_buf.clone(),
                              "reward": rew_buf.clone(), "terminated": term_buf.clone(),
                              "truncated": trunc_buf.clone()})
                batch["done"] = batch["terminated"]
                values = critic(batch["obs"]).squeeze(-1)
                next_values = torch.cat((values[1:], torch.zeros((1, 1))))[:values.shape[0]]  # the last: terminated
            adv = torch.from_numpy(gae(batch["reward"].numpy(), values.numpy(), next_values.numpy(),
                                       batch["terminated"].float().numpy(), batch["done"].float().numpy(),
                                       s.gamma, s.lmbda))
        returns = adv + values
        flat_obs, flat_act = batch["obs"].reshape(-1, env.obs_dim), batch["action"].reshape(-1)
        flat_logp, flat_adv, flat_ret = batch["logp"].reshape(-1), adv.reshape(-1), returns.reshape(-1)
        size = flat_obs.shape[0]
        mb = min(s.minibatch_size, size)
        for _ in range(s.epochs if size else 0):
            perm = torch.randperm(size)
            for lo in range(0, size - mb + 1, mb):
                idx = perm[lo:lo + mb]
                log_p = torch.log_softmax(actor(flat_obs[idx]), -1)
                new_logp = log_p.gather(-1, flat_act[idx].unsqueeze(-1)).squeeze(-1)
                entropy = -(log_p.exp() * log_p).sum(-1).mean()
                a = flat_adv[idx]
                a = (a - a.mean()) / a.std().clamp_min(1e-6) if a.numel() > 1 else a
                ratio = (new_logp - flat_logp[idx]).exp()
                pg = -torch.min(ratio * a, ratio.clamp(1 - s.clip_epsilon, 1 + s.clip_epsilon) * a).mean()
                v_loss = nn.functional.smooth_l1_loss(critic(flat_obs[idx]).squeeze(-1), flat_ret[idx])
                loss = pg - s.entropy_coeff * entropy + s.critic_coeff * v_loss
                optim.zero_grad(set_to_none=True)
                loss.backward()
                nn.utils.clip_grad_norm_(params, s.max_grad_norm)
                optim.step()
        done_frames += steps * n
        at = time.perf_counter() - start
        if eval_env is not None and target_steps is not None:
            with torch.no_grad():
                cleaned, played = greedy_check(eval_env, act_greedy, greedy_cap)
            if cleaned and played <= target_steps:
                solved = (at, done_frames)
                break
        if max_seconds is not None and at >= max_seconds:
            break
    wall = time.perf_counter() - start
    return {"solved_at_s": None if solved is None else solved[0],
            "solved_at_frames": None if solved is None else solved[1], "frames": done_frames, "wall_s": wall}
