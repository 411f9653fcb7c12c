"""The fast PPO path gives what TorchRL's plain parts give: values and GAE, the sampler."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.envs import TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MaskedCategorical, ProbabilisticActor
from torchrl.objectives.value import GAE

from components.env.env import CleaningEnv
from components.training.fast_policy import CategoricalSampler, sampler_for
from components.training.ppo import PPOConfig, PPOTrainer
from components.training.ppo_batch import write_values
from components.transforms.compose import make_transforms
from conftest import draw

KEYS = ["state_value", ("next", "state_value"), "advantage", "value_target"]


def _batch(n_envs: int = 16, steps: int = 30):
    """A Collector batch on a tiny room with a short cap: terminations and truncations both."""
    torch.manual_seed(0)
    env = TransformedEnv(CleaningEnv(draw("..", "#."), n_envs, seed=0, max_steps=6), make_transforms("all"))
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(frames_per_batch=n_envs * steps))
    collector = Collector(env, trainer.collect_policy, frames_per_batch=n_envs * steps, total_frames=-1,
                          auto_register_policy_transforms=False)
    batch = next(iter(collector))
    collector.shutdown()
    return trainer, batch


def test_write_values__gae_equals_torchrl_gae_with_its_value_network():
    trainer, batch = _batch()
    nxt = batch["next"]
    assert (nxt["terminated"]).any() and (nxt["truncated"] & ~nxt["terminated"]).any()
    plain = batch.clone()
    GAE(gamma=0.99, lmbda=0.95, value_network=trainer.critic, average_gae=False)(plain)
    fast = trainer.advantage(batch.clone())
    for key in KEYS:
        torch.testing.assert_close(fast[key], plain[key])


def test_write_values__one_sequence_of_whole_episodes_like_the_es_hold_gives():
    trainer, batch = _batch()
    seq = batch.reshape(-1).unsqueeze(0)  # [1, L]: rows one after another, each cut marked done
    seq["next", "done"][0, torch.arange(seq.shape[1]) % batch.shape[1] == batch.shape[1] - 1] = True
    plain = seq.clone()
    GAE(gamma=0.99, lmbda=0.95, value_network=trainer.critic, average_gae=False)(plain)
    fast = trainer.advantage(seq.clone())  # long: the vectorised GAE
    for key in KEYS:
        torch.testing.assert_close(fast[key], plain[key], rtol=1e-4, atol=1e-4)


def test_write_values__batch_of_one_step():
    trainer, batch = _batch(steps=1)
    out = write_values(batch.clone(), trainer.critic)
    torch.testing.assert_close(out["next", "state_value"], trainer.critic(batch["next"].clone())["state_value"])


def test_update__learns_from_selected_keys_only_and_reports_losses():
    trainer, batch = _batch()
    losses = trainer.update(batch.select(*trainer.learn_keys))
    assert {"objective", "critic", "entropy", "kl_approx", "clip_fraction"} <= set(losses)


def _actor(masked: bool) -> ProbabilisticActor:
    net = TensorDictModule(torch.nn.Linear(4, 5), in_keys=["observation"], out_keys=["logits"])
    if masked:
        return ProbabilisticActor(net, in_keys={"logits": "logits", "mask": "action_mask"},
                                  distribution_class=MaskedCategorical, return_log_prob=True)
    return ProbabilisticActor(net, in_keys=["logits"], distribution_class=torch.distributions.Categorical,
                              return_log_prob=True)


@pytest.mark.parametrize("masked", [False, True])
def test_sampler__same_keys_and_log_probs_as_the_actor(masked):
    actor = _actor(masked)
    sampler = sampler_for(actor)
    assert isinstance(sampler, CategoricalSampler)
    td = TensorDict({"observation": torch.randn(4000, 4), "action_mask": torch.rand(4000, 5) > 0.4}, [4000])
    td["action_mask"][:, 2] = True
    out = sampler(td.clone())
    ref = actor(td.clone())
    assert set(ref.keys()) == set(out.keys())
    for key in ref.keys():
        assert out[key].shape == ref[key].shape and out[key].dtype == ref[key].dtype
    torch.testing.assert_close(out["action_log_prob"], actor.get_dist(td.clone()).log_prob(out["action"]))
    if masked:
        assert out["action_mask"].gather(-1, out["action"].unsqueeze(-1)).all()


def test_sampler__draws_from_the_softmax_and_argmax_when_deterministic():
    torch.manual_seed(0)
    sampler = sampler_for(_actor(False))
    td = TensorDict({"observation": torch.randn(1, 4).expand(100_000, 4).clone()}, [100_000])
    out = sampler(td)
    freq = torch.bincount(out["action"], minlength=5).double() / 100_000
    probs = out["logits"][0].double().softmax(-1)
    assert torch.allclose(freq, probs, atol=0.01)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        greedy = sampler(td[:10].clone())
    assert (greedy["action"] == greedy["logits"].argmax(-1)).all()


def test_sampler_for__other_distributions_keep_the_actor():
    net = TensorDictModule(torch.nn.Linear(4, 10), in_keys=["observation"], out_keys=["loc"])
    actor = ProbabilisticActor(net, in_keys=["loc"], distribution_class=torch.distributions.Poisson)
    assert sampler_for(actor) is actor
