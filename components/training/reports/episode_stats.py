"""Episode metrics from collected batches, the same whatever shaping is on (SPEC section 3)."""

from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase


class EpisodeTracker:
    """Sums per-env returns across collector batches and reports the episodes that end.

    The return is that of the env's own reward (``"env_reward"`` when a shaping transform
    moved the shaped one into ``"reward"``), so runs with different shaping compare.

    Args:
        n_envs: batch size of the env.
        reachable: int64 ``[M]``: reachable tiles of each map of the env's bank.
    """

    def __init__(self, n_envs: int, reachable: torch.Tensor) -> None:
        self.reachable = reachable.cpu()
        self._ret = torch.zeros(n_envs, dtype=torch.float64)
        self._shaped = torch.zeros(n_envs, dtype=torch.float64)
        self.episodes = 0

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """Consume a ``[N, T]`` batch; return means over the episodes that ended in it."""
        nxt = batch["next"]
        reward = nxt.get("env_reward", nxt["reward"]).squeeze(-1).double().cpu()
        shaped = nxt["reward"].squeeze(-1).double().cpu()
        done = nxt["done"].squeeze(-1).cpu()
        returns, shaped_returns = [], []
        for t in range(done.shape[1]):
            self._ret += reward[:, t]
            self._shaped += shaped[:, t]
            d = done[:, t]
            if d.any():
                returns.append(self._ret[d].clone())
                shaped_returns.append(self._shaped[d].clone())
                self._ret[d] = 0.0
                self._shaped[d] = 0.0
        n = int(done.sum())
        self.episodes += n
        if n == 0:
            return {"episodes": 0.0}
        steps = nxt["step_count"].squeeze(-1).cpu()[done].double()
        cleaned = nxt["terminated"].squeeze(-1).cpu()[done].double()
        reach = self.reachable[batch["map_id"].cpu()[done]].double()
        left = nxt["dirty_left"].squeeze(-1).cpu()[done].double()
        coverage = (reach - left) / reach
        return {
            "episodes": float(n), "episode_steps": steps.mean().item(), "cleaned_all": cleaned.mean().item(),
            "coverage": coverage.mean().item(), "return": torch.cat(returns).mean().item(),
            "shaped_return": torch.cat(shaped_returns).mean().item(),
        }

    def state_dict(self) -> dict:
        return {"episodes": self.episodes}

    def load_state_dict(self, state: dict) -> None:
        self.episodes = int(state.get("episodes", 0))


def finite(metrics: dict[str, float]) -> dict[str, float]:
    """Drop non-finite values (MLflow refuses NaN in some stores)."""
    return {k: float(v) for k, v in metrics.items() if v is not None and math.isfinite(float(v))}
