"""ES across batches: a truncated episode never reaches learning, a finished one does whole."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.envs import StepCounter, TransformedEnv

from components.env.env import CleaningEnv
from components.training.elite_hold import EliteHold


class _Script(nn.Module):
    """Row 0 always heads east (cleans the 1x3 corridor in 2 steps), row 1 always west (stuck)."""

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        return torch.tensor([0, 4], dtype=torch.int64)[: observation.shape[0]]


def _scripted_batches(drawn_map, n_batches: int, steps_per_batch: int = 4, cap: int = 10):
    env = TransformedEnv(CleaningEnv(drawn_map("..."), 2, max_steps=cap, seed=0), StepCounter())
    policy = TensorDictModule(_Script(), in_keys=["step_count"], out_keys=["action"])
    collector = Collector(env, policy, frames_per_batch=2 * steps_per_batch, total_frames=-1,
                          auto_register_policy_transforms=False)
    batches = []
    for batch in collector:
        batches.append(batch.clone())
        if len(batches) == n_batches:
            break
    collector.shutdown()
    return batches


def test_elite_hold__truncated_episode_is_dropped_whole_across_batches(drawn_map):
    batches = _scripted_batches(drawn_map, n_batches=3)  # 12 steps: row 1 hits the cap at step 10
    assert batches[2]["next", "truncated"][1, 1, 0] and not batches[0]["next", "done"][1].any()
    hold = EliteHold(2)
    released = [hold(b) for b in batches]
    # Row 0 finishes every 2 steps: 2 episodes a batch, each released whole (2 transitions) at once.
    assert [r.shape for r in released] == [torch.Size([1, 4])] * 3
    for r in released:
        assert r["next", "terminated"].reshape(-1).tolist() == [False, True, False, True]
        assert (r["collector", "traj_ids"] != batches[0]["collector", "traj_ids"][1, 0]).all()
    # Row 1's 10 capped transitions (4 + 4 + 2 over three batches) never reach learning.
    assert (hold.batch_dropped, hold.batch_discarded, hold.episodes_dropped) == (1, 10, 1)
    assert hold.held == 2  # row 1's next episode has begun and waits
    assert hold.episodes_kept == 6 and hold.transitions_dropped == 10


def test_elite_hold__finished_episode_is_released_with_its_earlier_batches():
    # One env, 3 batches of 2 steps: an episode of 5 steps ends terminated in the third batch.
    def batch(step0: int, done_at: int | None) -> TensorDict:
        done = torch.zeros(1, 2, 1, dtype=torch.bool)
        if done_at is not None:
            done[0, done_at] = True
        steps = torch.arange(step0, step0 + 2).reshape(1, 2)
        return TensorDict({"t": steps, "next": {"done": done, "terminated": done.clone(),
                                                "truncated": torch.zeros_like(done)}}, [1, 2])

    hold = EliteHold(1)
    assert hold(batch(0, None)).shape == (1, 0) and hold(batch(2, None)).shape == (1, 0) and hold.held == 4
    out = hold(batch(4, 0))
    assert out["t"].tolist() == [[0, 1, 2, 3, 4]] and hold.held == 1 and hold.batch_kept == 1


def test_elite_hold__bad_arguments_raise():
    with pytest.raises(ValueError, match="n_envs: expected a positive integer"):
        EliteHold(0)
    with pytest.raises(ValueError, match=r"expected a batch \[n_envs=2, T\]"):
        EliteHold(2)(TensorDict({}, [3, 4]))
