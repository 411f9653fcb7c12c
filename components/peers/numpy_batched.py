"""A TorchRL batched env seen as numpy arrays with auto-reset: what peer libraries step.

Libraries such as stable-baselines3 expect ``reset() -> obs`` and
``step(actions) -> obs, rewards, dones, ...`` on numpy arrays, with envs that reset
themselves when an episode ends. ``NumpyBatchedEnv`` gives exactly that over any batched
TorchRL env (a ``CleaningEnv`` under its transforms), through TorchRL's own
``step_and_maybe_reset``: the observations, rewards and terminations are the env's own,
value for value. With ``mask_key`` it also gives the env's own mask of legal actions
(``variant=cleaner``'s ``"action_mask"``), for peers that mask their policy (sb3-contrib's
``MaskablePPO``). It needs no peer library itself (tests compare it without one).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase


@dataclass
class NumpyStep:
    """One batched step: ``obs`` is the next observation, or the reset one where ``dones``.

    ``terminal_obs`` holds the final observation of the rows in ``done_rows`` (in that
    order), before their reset; ``truncated`` marks the rows cut by the step cap.
    """

    obs: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    done_rows: np.ndarray
    terminal_obs: np.ndarray


class NumpyBatchedEnv:
    """Numpy view with auto-reset of a batched TorchRL env with a discrete ``"action"``.

    Args:
        env: a batched env (``batch_size = [N]``) writing ``obs_key``.
        obs_key: the observation the policy reads (float ``[N, D]``).
        mask_key: the env's bool ``[N, n_actions]`` mask of legal actions, which
            :meth:`action_masks` returns; None: the env has none.
    """

    def __init__(self, env: EnvBase, obs_key: str = "observation", mask_key: str | None = None) -> None:
        if len(env.batch_size) != 1:
            raise ValueError(f"env: expected a batched env with batch_size [N], got {tuple(env.batch_size)}")
        if obs_key not in env.observation_spec.keys(True):
            raise KeyError(f"obs_key: expected one of the env's observations "
                           f"{sorted(map(str, env.observation_spec.keys(True)))}, got {obs_key!r}")
        self.env = env
        self.obs_key = obs_key
        self.num_envs = int(env.batch_size[0])
        self.obs_shape = tuple(env.observation_spec[obs_key].shape[1:])
        self.n_actions = int(env.action_spec.space.n)
        if mask_key is not None:
            if mask_key not in env.observation_spec.keys(True):
                raise KeyError(f"mask_key: expected one of the env's observations "
                               f"{sorted(map(str, env.observation_spec.keys(True)))}, got {mask_key!r}")
            shape = tuple(env.observation_spec[mask_key].shape)
            if shape != (self.num_envs, self.n_actions):
                raise ValueError(f"mask_key: expected a mask of shape {(self.num_envs, self.n_actions)}, "
                                 f"got {mask_key!r} of shape {shape}")
        self.mask_key = mask_key
        self._td: TensorDictBase | None = None

    def seed(self, seed: int) -> None:
        self.env.set_seed(int(seed))

    def reset(self) -> np.ndarray:
        self._td = self.env.reset()
        return self._td.get(self.obs_key).numpy().copy()

    def action_masks(self) -> np.ndarray:
        """bool ``[N, n_actions]``: the legal actions of the current state of each row (where
        the last step ended an episode, of its reset state), the env's ``mask_key`` as it is."""
        if self.mask_key is None:
            raise ValueError("action_masks: expected an env with a mask (mask_key), got mask_key=None")
        if self._td is None:
            raise RuntimeError("expected reset() before action_masks(), got an env never reset")
        return self._td.get(self.mask_key).numpy().astype(bool, copy=True)

    def step(self, actions: np.ndarray) -> NumpyStep:
        """Step every row with ``actions`` (int ``[N]``); rows that end are reset."""
        if self._td is None:
            raise RuntimeError("expected reset() before step(), got a step on an env never reset")
        td = self._td
        td.set("action", torch.as_tensor(np.asarray(actions).reshape(self.num_envs), dtype=torch.int64))
        stepped, self._td = self.env.step_and_maybe_reset(td)
        nxt = stepped.get("next")
        dones = nxt.get("done").reshape(-1).numpy().copy()
        done_rows = np.flatnonzero(dones)
        terminal = nxt.get(self.obs_key).numpy()[done_rows].copy()
        return NumpyStep(
            obs=self._td.get(self.obs_key).numpy().copy(),
            rewards=nxt.get("reward").reshape(-1).numpy().astype(np.float32),
            dones=dones, terminated=nxt.get("terminated").reshape(-1).numpy().copy(),
            truncated=nxt.get("truncated").reshape(-1).numpy().copy(),
            done_rows=done_rows, terminal_obs=terminal)
