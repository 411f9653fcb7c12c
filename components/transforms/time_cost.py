"""``TimeCost``: a reward term for the seconds a robot spends on a step (driving and turning)."""

from __future__ import annotations

from collections.abc import Sequence

from tensordict import TensorDictBase
from torchrl.envs import Transform

from components.evaluation.metrics import CleaningTime


class TimeCost(Transform):
    """Adds ``-weight * (distance / speed_mps + turns * turn_s)`` to the reward.

    The cleaning time of the reports (``cleaning_time_s``) is what a robot pays for a path:
    metres at its driving speed plus 45-degree turns at its turning time. The paper's reward
    prices a turn at half a revisited tile, about 1.7x what the cleaning time does at the
    default speed (a straight move takes 1.67 s, a 45-degree turn 0.5 s), so a policy that
    learns on it alone gives up metres for turns. This term lets the learner see the time
    itself; the env's ``"distance"`` and ``"turns"`` reports, which the metrics use, are
    never touched.

    Args:
        weight: reward per second of cleaning time (>= 0); at 0.6 a straight 0.5 m move at
            0.3 m/s costs 1.0, a revisited tile's price in the paper's reward.
        speed_mps: driving speed (m/s, > 0), as ``eval.speed_mps``.
        turn_s: seconds per 45-degree turn (>= 0), as ``eval.turn_s``.
        in_keys: the reward and the env's distance and turns reports.
        out_keys: the reward written back.
    """

    def __init__(self, weight: float = 0.6, speed_mps: float = 0.3, turn_s: float = 0.5, *,
                 in_keys: Sequence[str] | None = None, out_keys: Sequence[str] | None = None) -> None:
        in_keys = list(in_keys) if in_keys is not None else ["reward", "distance", "turns"]
        out_keys = list(out_keys) if out_keys is not None else ["reward"]
        if len(in_keys) != 3 or len(out_keys) != 1:
            raise ValueError(f"expected in_keys (reward, distance, turns) and one out_key, got {in_keys}, {out_keys}")
        if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight >= 0:
            raise ValueError(f"weight: expected a number >= 0, got {weight!r}")
        time = CleaningTime(speed_mps, turn_s)  # the reports' prices, checked as they check them
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.weight, self.speed_mps, self.turn_s = float(weight), float(time.speed_mps), float(time.turn_s)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        if not self.weight:  # off: a recipe may list the term without using it
            return next_tensordict
        reward_key, distance_key, turns_key = self.in_keys
        reward = next_tensordict.get(reward_key)
        distance = next_tensordict.get(distance_key).to(reward.dtype)
        turns = next_tensordict.get(turns_key).to(reward.dtype)
        seconds = distance / self.speed_mps + turns * self.turn_s
        next_tensordict.set(self.out_keys[0], reward - self.weight * seconds.reshape(reward.shape))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return tensordict_reset

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        raise RuntimeError("TimeCost works inside an env (it shapes the step reward); "
                           "expected use as an env transform, got a call on a stored batch")
