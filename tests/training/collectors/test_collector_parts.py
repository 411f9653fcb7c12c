"""The parts of parallel collection that run in one process: the worker tag, the version stamp, the lag correction."""

from __future__ import annotations

import pickle

import pytest
import torch
from torchrl.collectors import Collector
from torchrl.envs.utils import check_env_specs

from components.training.collectors.lag_correction import decouple
from components.training.collectors.per_worker import PerWorker, worker_of
from components.training.collectors.versioned_policy import VERSION_KEY, VersionedPolicy
from components.training.collectors.worker_tag import WORKER_KEY, WorkerTag
from tests.training.collectors.helpers import force_action, learner, tiny_settings


def test_worker_tag__every_reset_and_step_carries_the_worker_and_the_specs_hold(tmp_path):
    env, _, _ = learner(tiny_settings(tmp_path))
    env = env.append_transform(WorkerTag(3))
    check_env_specs(env)
    rollout = env.rollout(5, break_when_any_done=False)
    assert rollout[WORKER_KEY].eq(3).all() and rollout["next", WORKER_KEY].eq(3).all()
    with pytest.raises(ValueError, match="worker: expected an integer >= 0, got -1"):
        WorkerTag(-1)


def test_versioned_policy__stamps_its_version_and_pickles_with_a_working_lean_forward(tmp_path):
    env, trainer, _ = learner(tiny_settings(tmp_path))
    policy = VersionedPolicy(trainer.collect_policy)
    td = env.reset()
    assert policy(td.clone())[VERSION_KEY].eq(0).all()
    assert policy.bump() == 1 and policy(td.clone())[VERSION_KEY].eq(1).all()
    copy = pickle.loads(pickle.dumps(policy))  # as a worker receives it
    force_action(trainer, 5)
    assert policy(td.clone())["action"].eq(5).all()
    assert not copy(td.clone())["action"].eq(5).all(), "the copy keeps its own weights until sent"
    copy.load_state_dict(policy.state_dict())
    out = copy(td.clone())
    assert out["action"].eq(5).all() and out[VERSION_KEY].eq(1).all()


def test_per_worker__untagged_and_joined_batches_share_one_state_tagged_ones_get_their_own():
    from tensordict import TensorDict

    made: list[int] = []
    states = PerWorker(lambda rows: made.append(rows) or f"w{len(made)}", "whole")
    untagged = TensorDict({}, batch_size=[4, 2])
    joined = TensorDict({WORKER_KEY: torch.tensor([[0, 0], [1, 1]])}, batch_size=[2, 2])
    one = TensorDict({WORKER_KEY: torch.full((3, 2), 1)}, batch_size=[3, 2])
    assert worker_of(untagged) is None and worker_of(joined) is None and worker_of(one) == 1
    assert states(untagged) == states(joined) == "whole"
    assert states(one) == states(one) == "w1" and made == [3]


def test_lag_correction__fresh_data_keeps_ppo_and_stale_data_clips_around_the_learner(tmp_path):
    env, trainer, _ = learner(tiny_settings(tmp_path))
    batch = next(iter(Collector(env, trainer.collect_policy, frames_per_batch=128, total_frames=-1,
                                auto_register_policy_transforms=False)))
    keys = trainer.loss.tensor_keys
    flat = trainer.advantage(batch.select(*trainer.learn_keys, strict=False)).reshape(-1)
    names = dict(action_key=keys.action, log_prob_key=keys.sample_log_prob, advantage_key=keys.advantage)
    fresh = flat.clone()
    stats = decouple(fresh, trainer.actor, **names)
    assert stats["is_weight_mean"] == pytest.approx(1.0, abs=1e-5)
    torch.testing.assert_close(fresh[keys.sample_log_prob], flat[keys.sample_log_prob])
    adv = flat[keys.advantage]
    torch.testing.assert_close(fresh[keys.advantage], (adv - adv.mean()) / adv.std(), atol=1e-4, rtol=1e-4)

    force_action(trainer, 2)  # the learner moved on: the batch is stale
    stale = flat.clone()
    stats = decouple(stale, trainer.actor, **names, cap=1.0)
    now = trainer.actor.get_dist(flat).log_prob(flat[keys.action])
    torch.testing.assert_close(stale[keys.sample_log_prob], now)
    weight = (now - flat[keys.sample_log_prob]).exp().clamp(max=1.0)
    torch.testing.assert_close(stale[keys.advantage].squeeze(-1), ((adv - adv.mean()) / adv.std()).squeeze(-1) * weight,
                               atol=1e-4, rtol=1e-4)
    assert 0 < stats["is_capped_share"] < 1 and stats["is_weight_mean"] < 1
