"""ES: exactly the truncated episodes are marked, counts of kept and dropped episodes."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import check_env_specs

from components.env.env import CleaningEnv
from components.transforms.elite_set import EliteSet


def expected_marks(done: list[bool], truncated: list[bool], drop_open: bool = False) -> list[bool]:
    """Per transition of one env: True unless its episode ends truncated; pure Python."""
    marks, episode = [], []
    for t, d in enumerate(done):
        episode.append(t)
        if d:
            marks.extend([not truncated[t]] * len(episode))
            episode = []
    marks.extend([not drop_open] * len(episode))
    return marks


def _mixed_rollout(drawn_map, drop_open: bool = False):
    # Rows alternate a 1x2 room (often finished within 6 random steps) and a 3x4 room
    # (never: it needs 11 moves), so the batch holds terminated, truncated and open episodes.
    maps = [drawn_map(".."), drawn_map("....", "....", "....")]
    es = EliteSet(drop_open_tails=drop_open)
    env = TransformedEnv(CleaningEnv(maps, 16, max_steps=6, seed=0), es)
    torch.manual_seed(0)
    return env, es, env.rollout(23, break_when_any_done=False)


@pytest.mark.parametrize("drop_open", [False, True])
def test_elite_set__marks_exactly_the_truncated_episodes(drawn_map, drop_open):
    env, es, rollout = _mixed_rollout(drawn_map, drop_open)
    es.mark(rollout)
    done = rollout["next", "done"].squeeze(-1)
    truncated = rollout["next", "truncated"].squeeze(-1)
    assert rollout["elite"].shape == (16, 23, 1) and rollout["elite"].dtype == torch.bool
    assert rollout["next", "terminated"].any() and truncated.any()
    for i in range(16):
        want = expected_marks(done[i].tolist(), truncated[i].tolist(), drop_open)
        assert rollout["elite"][i, :, 0].tolist() == want


def test_elite_set__counts_kept_and_dropped_episodes(drawn_map):
    env, es, rollout = _mixed_rollout(drawn_map)
    terminated = int(rollout["next", "terminated"].sum())
    truncated = int(rollout["next", "truncated"].sum())
    assert (es.episodes_kept, es.episodes_dropped) == (terminated, truncated)
    assert es.dropped_fraction == pytest.approx(truncated / (terminated + truncated))
    es.mark(rollout)
    assert (es.batch_kept, es.batch_dropped) == (terminated, truncated)
    assert es.batch_open == int((~rollout["next", "done"][:, -1, 0]).sum())
    es.reset_counts()
    assert es.episodes_kept == es.episodes_dropped == 0 and es.dropped_fraction == 0.0


def test_elite_set__mark_on_a_hand_made_batch():
    done = torch.tensor([[0, 1, 0, 0, 1, 0], [0, 0, 1, 0, 0, 0]], dtype=torch.bool)
    trunc = torch.tensor([[0, 1, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]], dtype=torch.bool)
    batch = TensorDict({"next": {"done": done.unsqueeze(-1), "truncated": trunc.unsqueeze(-1)}}, [2, 6])
    out = EliteSet().forward(batch)
    assert out["elite"].squeeze(-1).int().tolist() == [[0, 0, 1, 1, 1, 1], [1, 1, 1, 1, 1, 1]]


def test_elite_set__max_steps_truncates_earlier_than_the_env(drawn_map):
    env = TransformedEnv(CleaningEnv(drawn_map("....", "...."), 2, max_steps=500), EliteSet(max_steps=3))
    td = env.reset()
    for t in range(3):
        td["action"] = torch.tensor([2, 2])  # north: into the wall, never finishing
        out, td = env.step_and_maybe_reset(td)
    assert out["next", "truncated"].all() and out["next", "done"].all()
    assert env.transform.episodes_dropped == 2
    assert td["step_count"].squeeze(-1).tolist() == [0, 0]


def test_elite_set__bad_arguments_raise():
    with pytest.raises(ValueError, match="expected"):
        EliteSet(max_steps=0)
    with pytest.raises(ValueError, match="expected a batch with a time dimension"):
        EliteSet().mark(TensorDict({}, []))


@pytest.mark.parametrize("n", [1, 64])
def test_elite_set__specs_pass_check_env_specs(drawn_map, n):
    check_env_specs(TransformedEnv(CleaningEnv(drawn_map("...",), n, max_steps=2), EliteSet(max_steps=1)))
