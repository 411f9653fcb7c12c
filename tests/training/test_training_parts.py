"""PPO/DQN updates, the episode tracker, checkpoints and the shared loop on tiny maps."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.envs import TransformedEnv

from components.env.env import CleaningEnv
from components.training.run_state.checkpoint import load_checkpoint, load_latest, previous_path, save_checkpoint
from components.training.dqn import DQNConfig, DQNTrainer
from components.training.reports.episode_stats import EpisodeTracker
from components.training.loop import LoopConfig, LoopState, make_collector, train_loop
from components.training.ppo import PPOConfig, PPOTrainer
from components.training.ppo_batch import minibatches
from components.transforms.compose import make_transforms
from conftest import draw


def tiny_env(n: int = 8) -> TransformedEnv:
    return TransformedEnv(CleaningEnv(draw("....", "..#."), n, seed=0, max_steps=20), make_transforms("all"))


def params(module: torch.nn.Module) -> torch.Tensor:
    return torch.cat([p.detach().flatten().clone() for p in module.parameters()])


@torch.no_grad()
def collect(env: TransformedEnv, policy, steps: int = 16):
    return env.rollout(steps, policy, break_when_any_done=False)


def test_ppo__update_moves_the_actor_and_reports_losses():
    env = tiny_env()
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(frames_per_batch=128, minibatch_size=64, epochs=1))
    before = params(trainer.actor)
    losses = trainer.update(collect(env, trainer.actor))
    assert not torch.equal(before, params(trainer.actor))
    assert {"objective", "critic", "entropy"} <= set(losses)


def test_ppo__nothing_kept_means_no_update():
    env = tiny_env()
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(frames_per_batch=128, minibatch_size=64))
    batch = collect(env, trainer.actor)
    before = params(trainer.actor)
    assert trainer.update(batch, keep=torch.zeros(batch.shape, dtype=torch.bool)) == {}
    assert torch.equal(before, params(trainer.actor))


def test_dqn__learns_only_after_warmup_and_anneals_epsilon():
    env = tiny_env()
    cfg = DQNConfig(frames_per_batch=128, batch_size=32, warmup_frames=200, eps_frames=1000, updates_per_batch=2)
    trainer = DQNTrainer(18, env.action_spec, cfg)
    before = params(trainer.qnet)
    trainer.update(collect(env, trainer.collect_policy))
    assert torch.equal(before, params(trainer.qnet))  # 128 frames < warm-up
    out = trainer.update(collect(env, trainer.collect_policy))
    assert "td" in out and not torch.equal(before, params(trainer.qnet))
    trainer.step_schedules(500)
    assert float(trainer.explore.eps) == pytest.approx(1.0 + 0.5 * (0.05 - 1.0))


def test_dqn__dueling_head_is_used():
    env = tiny_env()
    trainer = DQNTrainer(18, env.action_spec, DQNConfig(dueling=True))
    assert trainer.algo == "dueling_dqn"
    assert any("advantage" in name for name, _ in trainer.qnet.named_parameters())


def _batch(rewards, dones, terminated, steps, left):
    """A hand-made [1, T] batch of the keys the tracker reads."""
    t = len(rewards)
    col = lambda v, dt: torch.tensor(v, dtype=dt).reshape(1, t, 1)  # noqa: E731
    return TensorDict({
        "map_id": torch.zeros(1, t, dtype=torch.long),
        "next": {"reward": col(rewards, torch.float32), "done": col(dones, torch.bool),
                 "terminated": col(terminated, torch.bool), "step_count": col(steps, torch.long),
                 "dirty_left": col(left, torch.long)},
    }, batch_size=[1, t])


def test_episode_tracker__returns_span_batches():
    tracker = EpisodeTracker(1, torch.tensor([5]))
    first = tracker.update(_batch([-1.0, 0.0], [False, False], [False, False], [1, 2], [4, 3]))
    assert first == {"episodes": 0.0}
    second = tracker.update(_batch([-2.0, 0.0], [True, False], [False, False], [3, 1], [2, 4]))
    assert second["episodes"] == 1.0
    assert second["return"] == pytest.approx(-3.0)
    assert second["episode_steps"] == 3.0
    assert second["coverage"] == pytest.approx(3 / 5)
    assert second["cleaned_all"] == 0.0


def test_checkpoint__round_trip_and_refuses_foreign_files(tmp_path):
    path = save_checkpoint(tmp_path / "a" / "last.pt", {"trainer": {"w": torch.ones(2)}, "loop": {"frames": 3}})
    state = load_checkpoint(path)
    assert state["loop"]["frames"] == 3 and torch.equal(state["trainer"]["w"], torch.ones(2))
    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="expected format"):
        load_checkpoint(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError, match="no such file"):
        load_checkpoint(tmp_path / "missing.pt")


def test_loop__budget_stops_and_a_resumed_state_continues_counting():
    env = tiny_env(16)
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(frames_per_batch=256, minibatch_size=128, epochs=1))
    seen: list[int] = []
    checkpoints: list[dict] = []
    cfg = LoopConfig(frames=512, checkpoint_every=1, progress=False)
    state = train_loop(env, trainer, cfg, on_metrics=lambda m, step: seen.append(step),
                       on_checkpoint=checkpoints.append)
    assert state.frames == 512 and state.iteration == 2 and seen == [256, 512]
    assert checkpoints[-1]["loop"]["frames"] == 512
    resumed = LoopState(**checkpoints[-1]["loop"])
    state = train_loop(env, trainer, LoopConfig(frames=1024, progress=False), state=resumed,
                       on_metrics=lambda m, step: seen.append(step))
    assert seen == [256, 512, 768, 1024] and state.iteration == 4


def test_ppo__truncation_bootstraps_and_termination_does_not():
    env = tiny_env(2)
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(gamma=0.5, lmbda=1.0))
    batch = collect(env, trainer.actor, steps=1)
    batch["next", "reward"].zero_()
    batch["next", "done"][:] = True
    batch["next", "terminated"][:] = torch.tensor([[[True]], [[False]]])
    batch["next", "truncated"][:] = torch.tensor([[[False]], [[True]]])
    with torch.no_grad():
        trainer.advantage(batch)
        next_value = trainer.critic(batch["next"].clone())["state_value"]
    target = batch["value_target"]
    assert target[0, 0].item() == pytest.approx(0.0)  # terminated: nothing after it
    assert target[1, 0].item() == pytest.approx(0.5 * next_value[1, 0].item(), abs=1e-5)  # truncated: bootstrap


def test_checkpoint__keeps_the_previous_one_and_falls_back_to_it(tmp_path):
    last = tmp_path / "run" / "last.pt"
    save_checkpoint(last, {"loop": {"frames": 1}})
    save_checkpoint(last, {"loop": {"frames": 2}})
    assert previous_path(last).name == "last.prev.pt"
    assert load_checkpoint(previous_path(last))["loop"]["frames"] == 1
    assert load_latest(last)[0]["loop"]["frames"] == 2
    last.write_bytes(last.read_bytes()[:40])  # cut short (a full disk, a copy interrupted)
    state, used = load_latest(last)
    assert state["loop"]["frames"] == 1 and used == previous_path(last)
    previous_path(last).write_bytes(b"garbage")
    with pytest.raises(ValueError, match=r"last.pt.*cannot be read.*last.prev.pt.*cannot be read"):
        load_latest(last)
    with pytest.raises(FileNotFoundError):
        load_latest(tmp_path / "none" / "last.pt")
    assert not list((tmp_path / "run").glob("*.tmp"))


def test_loop__a_finished_state_collects_nothing_more():
    env = tiny_env(16)
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(frames_per_batch=256, minibatch_size=128, epochs=1))
    seen: list[int] = []
    before = params(trainer.actor)
    done = LoopState(iteration=2, frames=512)
    state = train_loop(env, trainer, LoopConfig(frames=512, progress=False), state=done,
                       on_metrics=lambda m, step: seen.append(step), on_checkpoint=seen.append)
    assert state.frames == 512 and state.iteration == 2 and seen == []
    assert torch.equal(params(trainer.actor), before)


def _anchored(coeff: float, warmup: int = 0) -> tuple[TransformedEnv, PPOTrainer]:
    env = tiny_env()
    config = PPOConfig(frames_per_batch=128, minibatch_size=64, epochs=2, lr=0.05, anchor_coeff=coeff,
                       critic_warmup=warmup)
    return env, PPOTrainer(18, env.action_spec, config)


def test_ppo_anchor__taken_when_the_actor_starts_learning_and_frozen():
    env, trainer = _anchored(1.0, warmup=256)
    trainer.step_schedules(0)
    assert trainer.anchor.network is None  # critic warm-up: nothing to anchor to yet
    trainer.step_schedules(256)
    anchor = params(trainer.anchor.network)
    assert torch.equal(anchor, params(trainer.actor))
    losses = trainer.update(collect(env, trainer.actor))
    assert torch.equal(anchor, params(trainer.anchor.network))  # the anchor does not learn
    assert not torch.equal(anchor, params(trainer.actor))
    assert losses["anchor"] >= 0.0


def test_ppo_anchor__kl_is_zero_at_the_anchor_and_holds_the_policy_closer():
    torch.manual_seed(0)
    env, free = _anchored(0.0)
    torch.manual_seed(0)
    _, held = _anchored(5.0)
    held.step_schedules(0)
    batch = collect(env, free.actor, steps=32)
    flat = batch.reshape(-1)
    assert held.anchor.loss(flat).item() == pytest.approx(0.0, abs=1e-6)
    for _ in range(5):
        free.update(batch.clone())
        held.update(batch.clone())
    start = torch.log_softmax(held.anchor.network(flat["observation"]), -1)

    def kl_to_start(trainer: PPOTrainer) -> float:
        log_p = torch.log_softmax(trainer.actor[0].module(flat["observation"]), -1)
        return (log_p.exp() * (log_p - start)).sum(-1).mean().item()

    assert kl_to_start(held) < 0.5 * kl_to_start(free)


def test_ppo_anchor__survives_a_checkpoint_round_trip():
    env, trainer = _anchored(1.0)
    trainer.step_schedules(0)
    trainer.update(collect(env, trainer.actor))
    state = trainer.state_dict()
    _, restored = _anchored(1.0)
    restored.load_state_dict(state)
    assert torch.equal(params(restored.anchor.network), params(trainer.anchor.network))


def test_ppo_anchor__negative_weight_is_refused():
    with pytest.raises(ValueError, match="anchor_coeff"):
        PPOConfig(anchor_coeff=-0.1)


def test_ppo_anchor__masked_moves_give_finite_gradients():
    from components.training.fast_policy import CategoricalSampler
    from components.training.kl_anchor import KLAnchor
    from tensordict.nn import TensorDictModule

    torch.manual_seed(0)
    net = TensorDictModule(torch.nn.Linear(4, 8), in_keys=["observation"], out_keys=["logits"])
    anchor = KLAnchor(net, CategoricalSampler(net, mask_key="action_mask"), 1.0)
    anchor.take()
    with torch.no_grad():
        net.module.weight.add_(torch.randn_like(net.module.weight))
    mask = torch.rand(16, 8) < 0.5
    mask[:, 0] = True
    batch = TensorDict({"observation": torch.randn(16, 4), "action_mask": mask}, [16])
    loss = anchor.loss(batch)
    loss.backward()
    assert torch.isfinite(loss) and loss.item() > 0
    assert all(torch.isfinite(p.grad).all() for p in net.module.parameters())


def test_loop__collects_with_one_thread_updates_with_the_callers_count_and_restores_it():
    env = tiny_env()
    trainer = PPOTrainer(18, env.action_spec, PPOConfig(frames_per_batch=64, minibatch_size=32, epochs=1))
    seen: dict[str, set[int]] = {"collect": set(), "update": set()}
    update = trainer.update

    def counted_update(batch, *args, **kwargs):
        seen["update"].add(torch.get_num_threads())
        return update(batch, *args, **kwargs)
    trainer.update = counted_update
    collector = make_collector(env, trainer)

    def batches():  # resumed by the loop for each batch, so it sees the count the batch was collected with
        for batch in collector:
            seen["collect"].add(torch.get_num_threads())
            yield batch
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        train_loop(env, trainer, LoopConfig(frames=192, progress=False), collector=batches())
        assert seen == {"collect": {1}, "update": {2}} and torch.get_num_threads() == 2
        next(iter(collector))  # a collector passed in is the caller's: the loop left it running
    finally:
        collector.shutdown()
        torch.set_num_threads(before)


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_loop_config__thread_counts_must_be_positive_integers(bad):
    with pytest.raises(ValueError, match="train.collect_threads: expected a positive integer or null"):
        LoopConfig(frames=8, collect_threads=bad)
    with pytest.raises(ValueError, match="train.update_threads: expected a positive integer or null"):
        LoopConfig(frames=8, update_threads=bad)


def test_ppo_minibatches__each_pass_is_one_permutation_cut_into_whole_minibatches():
    flat = TensorDict({"i": torch.arange(10), "x": torch.arange(20.0).reshape(10, 2)}, [10])
    torch.manual_seed(3)
    got = [mb["i"].tolist() for mb in minibatches(flat, 4, epochs=2)]
    torch.manual_seed(3)
    perms = [torch.randperm(10), torch.randperm(10)]
    # Two passes of two minibatches; the last 2 rows of each permutation fill no minibatch.
    assert got == [p[s:s + 4].tolist() for p in perms for s in (0, 4)]
    assert all(torch.equal(mb["x"], flat["x"][mb["i"]]) for mb in minibatches(flat, 4, epochs=1))
