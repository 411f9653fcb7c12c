"""``StackedValueShaping``: the paper's RS, a bonus ``R**k`` for a streak of ``k`` good steps."""

from __future__ import annotations

from typing import ClassVar

import decimal
import math

import torch
from tensordict import TensorDictBase
from torchrl.data import Composite, Unbounded
from torchrl.envs import Transform

from components.transforms.ops.common import batch_rows, check_choice
from components.transforms.ops.shaping_numba import stacked_value_step

STREAK_SOURCES = ("reward", "tile")
_F32_MAX = float(torch.finfo(torch.float32).max)
#: Headroom below float32's max left to the bonus: sums of up to 1000 capped steps stay finite.
HEADROOM = 1e3


def max_base() -> float:
    """The largest base whose first bonus ``base**1`` fits: past it even ``k = 1`` overflows."""
    return _F32_MAX / HEADROOM


def check_base(base: object) -> float:
    """``base`` as a float if it is a usable ``R``: finite, > 0 and at most :func:`max_base`.

    Raises:
        ValueError: anything else (a larger base would cap the streak at 0, i.e. a constant
            ``+1`` bonus, silently).
    """
    if isinstance(base, bool) or not isinstance(base, (int, float)) or not math.isfinite(base) or base <= 0:
        raise ValueError(f"base: expected a positive number (finite; the paper's R = 1.5), got {base!r}")
    if base > max_base():
        raise ValueError(f"base: expected at most {max_base():.3g} (a larger R overflows float32 at the first "
                         f"step of a streak), got {base!r}")
    return float(base)


def auto_cap(base: float) -> int | None:
    """The largest ``k`` with ``base**k <= float32 max / HEADROOM``; None when ``base <= 1``."""
    if base <= 1.0:
        return None
    k = int(math.floor(math.log(_F32_MAX / HEADROOM) / math.log(base)))
    while k > 0 and base ** k > _F32_MAX / HEADROOM:  # guard the float rounding of log
        k -= 1
    return k


def power_table(base: float, cap: int) -> torch.Tensor:
    """``base**k`` for ``k = 0..cap`` in float64, each correctly rounded: the same bits on every machine.

    ``torch.pow``'s CPU kernel is chosen by instruction set at run time and its float64 results
    differ in the last bit between them (docs/reliability.md, "What is reproducible"); decimal
    arithmetic is software, and 40 digits keep ``cap`` products far below float64's rounding.
    """
    context = decimal.Context(prec=40)
    b, power, out = decimal.Decimal(base), decimal.Decimal(1), [1.0]
    for _ in range(cap):
        power = context.multiply(power, b)
        out.append(float(power))
    return torch.tensor(out, dtype=torch.float64)


class StackedValueShaping(Transform):
    """Reward shaping with the stacked value (SPEC section 5, the paper's RS).

    Keeps a streak ``k`` per env, 0 at every episode start (only the rows a partial reset
    names are reset). After each step ``k = k + 1`` if the streak reward is ``>= 0``, else
    ``k = 0``; then ``base**k`` is added to the reward. With ``base=1.5``: three +1 steps
    give ``3 + 1.5 + 2.25 + 3.375 = 10.125``; three -1 steps give ``-3 + 3 * 1 = 0``.

    Never a non-finite reward: ``k`` is capped at the largest value with
    ``base**k <= float32 max / 1000`` (``k = 201`` for ``base = 1.5``; no cap is needed for
    ``base <= 1``) or at ``max_streak``, whichever is smaller; the sum is formed in float64
    and clamped to the float32 range before it is cast back.

    Changes / adds (every step):
        ``"reward"`` float32 ``[N, 1]``: the shaped reward, which training reads.
        ``"env_reward"`` float32 ``[N, 1]`` (observation): the env's unshaped reward.
        ``"stacked_value"`` int64 ``[N, 1]`` (observation): the streak ``k`` after the step.
        At reset both observations are 0. Episode metrics (SPEC section 3) are untouched.

    Args:
        base: ``R``, > 0 (the paper: 1.5).
        streak_source: what the streak reads: ``"reward"`` (the env's reward, tile + turn,
            so a turn breaks a streak; the default) or ``"tile"`` (the tile reward alone).
        max_streak: an optional cap on ``k`` (>= 0).
        in_keys: the reward key, then the tile-reward key.
        out_keys: the shaped-reward key, then the unshaped-reward and streak keys.
    """

    #: Its name in run params and tables (``variant.rs.<arg>``).
    short_name: ClassVar[str] = "rs"

    def __init__(self, base: float = 1.5, *, streak_source: str = "reward", max_streak: int | None = None,
                 in_keys: list[str] | None = None, out_keys: list[str] | None = None) -> None:
        base = check_base(base)
        if max_streak is not None and (isinstance(max_streak, bool) or not isinstance(max_streak, int)
                                       or max_streak < 0):
            raise ValueError(f"max_streak: expected None or an integer >= 0, got {max_streak!r}")
        in_keys = list(in_keys) if in_keys is not None else ["reward", "tile_reward"]
        out_keys = list(out_keys) if out_keys is not None else ["reward", "env_reward", "stacked_value"]
        if len(in_keys) != 2 or len(out_keys) != 3:
            raise ValueError(f"expected 2 in_keys (reward, tile reward) and 3 out_keys (shaped, unshaped, "
                             f"streak), got in_keys={in_keys}, out_keys={out_keys}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.base = base
        self.streak_source = check_choice("streak_source", streak_source, STREAK_SOURCES)
        caps = [c for c in (auto_cap(self.base), max_streak) if c is not None]
        self.k_cap: int | None = min(caps) if caps else None
        self.register_buffer("k", torch.zeros(0, 1, dtype=torch.int64))
        self._powers: torch.Tensor | None = None

    def _streak_state(self, shape: torch.Size, device: torch.device) -> torch.Tensor:
        if self.k.shape != shape or self.k.device != device:
            self._set_streak(torch.zeros(shape, dtype=torch.int64, device=device))
        return self.k

    def _power_table(self, device: torch.device) -> torch.Tensor:
        """``base**k`` in float64 for ``k = 0..k_cap`` on ``device`` (needs a cap)."""
        table = self._powers
        if table is None or table.device != device:
            table = power_table(self.base, self.k_cap).to(device)
            self._powers = table
        return table

    def _bonus(self, k: torch.Tensor) -> torch.Tensor:
        """``base**k`` in float64: a lookup table up to the cap (``index_select`` beats ``pow``
        and, unlike ``table[k]``, opens no parallel region for a small batch)."""
        if self.k_cap is None:
            return torch.pow(self.base, k.to(torch.float64))
        return self._power_table(k.device).index_select(0, k.reshape(-1)).reshape(k.shape)

    def _set_streak(self, k: torch.Tensor) -> None:
        # The buffer is replaced, never written in place (the step's output holds it too);
        # straight into ``_buffers``: nn.Module.__setattr__'s checks cost more than this step's math.
        self._buffers["k"] = k

    def _kernel_applies(self, reward: torch.Tensor, streak_reward: torch.Tensor, k: torch.Tensor) -> bool:
        """The numba step runs on CPU float32 rewards, with a cap (its power table)."""
        return (self.k_cap is not None and reward.device.type == "cpu" and reward.dtype == torch.float32
                and streak_reward.dtype == torch.float32 and streak_reward.shape == reward.shape
                and k.shape == reward.shape)

    def shape_reward(self, reward: torch.Tensor, streak_reward: torch.Tensor) -> torch.Tensor:
        """Advance the streak by one step and return the shaped reward (same shape, dtype)."""
        k_prev = self._streak_state(reward.shape, reward.device)
        if self._kernel_applies(reward, streak_reward, k_prev):
            k, shaped = torch.empty_like(k_prev), torch.empty_like(reward)
            stacked_value_step(reward.reshape(-1).numpy(), streak_reward.reshape(-1).numpy(),
                               k_prev.reshape(-1).numpy(), self._power_table(reward.device).numpy(),
                               k.view(-1).numpy(), shaped.view(-1).numpy())
            self._set_streak(k)
            return shaped
        k = (k_prev + 1) * (streak_reward >= 0)
        if self.k_cap is not None:
            k = k.clamp_(max=self.k_cap)
        self._set_streak(k)
        shaped = reward.to(torch.float64) + self._bonus(k)
        return shaped.clamp_(-_F32_MAX, _F32_MAX).to(reward.dtype)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward_key, tile_key = self.in_keys
        shaped_key, env_key, k_key = self.out_keys
        reward = batch_rows(next_tensordict, reward_key)
        streak = reward if self.streak_source == "reward" else batch_rows(next_tensordict, tile_key)
        next_tensordict.set(env_key, reward)
        next_tensordict.set(shaped_key, self.shape_reward(reward, streak))
        next_tensordict.set(k_key, self.k)  # a new tensor every step: no clone needed
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        _, env_key, k_key = self.out_keys
        shape = (*tensordict_reset.batch_size, 1)
        k = self._streak_state(torch.Size(shape), tensordict_reset.device or self.k.device)
        mask = tensordict.get("_reset", None) if tensordict is not None else None
        self._set_streak(torch.zeros_like(k) if mask is None else torch.where(mask.reshape(shape), 0, k))
        tensordict_reset.set(env_key, torch.zeros(shape, dtype=torch.float32, device=self.k.device))
        tensordict_reset.set(k_key, self.k)  # a new tensor: no clone needed
        return tensordict_reset

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise NotImplementedError("StackedValueShaping keeps a per-env streak: use it inside a TransformedEnv")

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        shape, device = (*observation_spec.shape, 1), observation_spec.device
        _, env_key, k_key = self.out_keys
        observation_spec[env_key] = Unbounded(shape=shape, dtype=torch.float32, device=device)
        observation_spec[k_key] = Unbounded(shape=shape, dtype=torch.int64, device=device)
        return observation_spec

    def transform_reward_spec(self, reward_spec: Composite) -> Composite:
        """The shaped reward keeps the env reward's key, shape and dtype."""
        return reward_spec
