"""stable-baselines3's ``VecEnv`` over the peers' own numba env (``peer_env.py``): SB3 as its users run it.

One batched kernel call a step; SB3's auto-reset rules: at a done row the returned
observation is the reset one, ``infos[i]["terminal_observation"]`` the final one, and
``"TimeLimit.truncated"`` marks rows cut by the step cap (SB3 bootstraps those). Needs the
extra ``peers``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from benchmarks.peers.env import PeerCleaningEnv


class PeerVecEnv(VecEnv):
    """SB3 ``VecEnv`` over a ``PeerCleaningEnv``."""

    render_mode = None

    def __init__(self, env: PeerCleaningEnv) -> None:
        self.inner = env
        obs_space = spaces.Box(-np.inf, np.inf, shape=(env.obs_dim,), dtype=np.float32)
        super().__init__(env.n_envs, obs_space, spaces.Discrete(8))
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        if seed is not None:
            self.inner.seed(seed)
        self._reset_seeds()
        return self.inner.reset().copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        # Copies: SB3 keeps the observation as its next step's input while the env steps on.
        obs, rewards, terminated, truncated = self.inner.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for row in np.flatnonzero(dones):
            infos[row] = {"terminal_observation": self.inner.terminal_obs[row].copy(),
                          "TimeLimit.truncated": bool(truncated[row])}
        return obs.copy(), rewards.copy(), dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self.inner, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.inner, attr_name, value)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        return [getattr(self.inner, method_name)(*args, **kwargs)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any):
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)
