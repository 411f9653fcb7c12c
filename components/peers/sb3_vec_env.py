"""``CleaningVecEnv``: stable-baselines3's ``VecEnv`` over a TorchRL batched env.

Needs the optional extra ``peers`` (``pip install -e '.[peers]'``). SB3 steps the very
env this project trains on (a ``CleaningEnv`` under its variant's transforms), one
batched call per step, so a comparison of trainers compares trainers, not envs. Over an
env with a mask of legal actions (``NumpyBatchedEnv(..., mask_key="action_mask")``) it
serves sb3-contrib's ``MaskablePPO``, which reads the masks through
``env_method("action_masks")``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvStepReturn

from components.peers.numpy_batched import NumpyBatchedEnv


class CleaningVecEnv(VecEnv):
    """SB3 ``VecEnv`` with SB3's auto-reset rules: at a done row the returned observation is
    the reset one, and ``infos[i]["terminal_observation"]`` the final one;
    ``"TimeLimit.truncated"`` marks rows cut by the step cap (SB3 bootstraps those)."""

    render_mode = None

    def __init__(self, env: NumpyBatchedEnv) -> None:
        self.inner = env
        obs_space = spaces.Box(-np.inf, np.inf, shape=env.obs_shape, dtype=np.float32)
        super().__init__(env.num_envs, obs_space, spaces.Discrete(env.n_actions))
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        if seed is not None:
            self.inner.seed(seed)
        self._reset_seeds()
        return self.inner.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        step = self.inner.step(self._actions)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for j, row in enumerate(step.done_rows):
            infos[row] = {"terminal_observation": step.terminal_obs[j],
                          "TimeLimit.truncated": bool(step.truncated[row] and not step.terminated[row])}
        return step.obs, step.rewards, step.dones, infos

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        owner = self.inner if hasattr(self.inner, attr_name) else self
        return [getattr(owner, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        setattr(self.inner, attr_name, value)

    def has_attr(self, attr_name: str) -> bool:
        if attr_name == "action_masks":  # what sb3-contrib's is_masking_supported asks
            return self.inner.mask_key is not None
        return super().has_attr(attr_name)

    def env_method(self, method_name: str, *args: Any, indices: Any = None, **kwargs: Any) -> list[Any]:
        """The inner env's method, called once for the whole batch; ``action_masks`` gives one
        bool row per env of ``indices`` (the per-env list that ``get_action_masks`` stacks)."""
        if method_name == "action_masks":
            masks = self.inner.action_masks()
            return list(masks[np.asarray(self._indices(indices), dtype=np.int64)])
        return [getattr(self.inner, method_name)(*args, **kwargs)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)
