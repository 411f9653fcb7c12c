"""The policy planner: a training checkpoint acts through the same runner as the planners."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import TransformedEnv

from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.evaluation.runner import evaluate_planner
from components.planners.base import PlannerContext
from components.planners.policy import PolicyPlanner, observation_transforms
from components.training.run_state.checkpoint import save_checkpoint
from components.training.networks import make_actor, make_qnet
from components.transforms.compose import make_transforms

VARIANT_ALL = {"name": "all", "elite": True, "transforms": [
    {"_target_": "components.transforms.local_view.LocalTileRewards", "window": 3},
    {"_target_": "components.transforms.nearest_dirty.NearestDirty", "metric": "path", "encoding": "raw"},
    {"_target_": "components.transforms.stacked_shaping.StackedValueShaping", "base": 1.5},
    {"_target_": "components.transforms.elite_set.EliteSet"},
]}


def _obs_dim(room) -> int:
    env = TransformedEnv(CleaningEnv(room, 1), make_transforms(observation_transforms(VARIANT_ALL)))
    return int(env.observation_spec["observation"].shape[-1])


def _checkpoint(tmp_path, kind: str, variant=VARIANT_ALL):
    room = load_room("empty5x5")
    dim = _obs_dim(room)
    torch.manual_seed(0)
    if kind == "actor":
        net, key = make_actor(dim, 8, [16]), "actor"
        spec = {"kind": "actor", "obs_dim": dim, "hidden": [16], "activation": "tanh", "n_actions": 8}
    else:
        from torchrl.data import Categorical

        net, key = make_qnet(dim, 8, [16], Categorical(8, shape=torch.Size([]))), "qnet"
        spec = {"kind": "qnet", "obs_dim": dim, "hidden": [16], "activation": "relu", "n_actions": 8, "dueling": False}
    return save_checkpoint(tmp_path / f"{kind}.pt", {"policy_spec": spec, "trainer": {key: net.state_dict()},
                                                      "variant": variant, "algo": "ppo"})


@pytest.mark.parametrize("kind", ["actor", "qnet"])
def test_policy__a_checkpoint_plays_episodes_through_the_runner(tmp_path, kind):
    room = load_room("empty5x5")
    planner = PolicyPlanner.from_context(PlannerContext(checkpoint=str(_checkpoint(tmp_path, kind))))
    result = evaluate_planner(planner, lambda n: CleaningEnv(room, n, max_steps=60, seed=0), 2, name="policy")
    summary = result.summary()
    assert summary["episodes"] == 2 and len(summary["path"]) == result.episodes[0].steps + 1
    assert all(0 < ep.coverage <= 1 for ep in result.episodes)
    again = evaluate_planner(planner, lambda n: CleaningEnv(room, n, max_steps=60, seed=0), 1)
    assert again.path == result.path  # greedy (argmax): the same episode


def test_policy__bad_checkpoints_are_refused_clearly(tmp_path):
    with pytest.raises(ValueError, match="eval.checkpoint: expected a checkpoint file"):
        PolicyPlanner.from_context(PlannerContext())
    with pytest.raises(FileNotFoundError, match="no such file"):
        PolicyPlanner.from_checkpoint(tmp_path / "missing.pt")
    evil = {"transforms": [{"_target_": "os.system", "command": "true"}]}
    with pytest.raises(ValueError, match="expected transforms under components.transforms"):
        PolicyPlanner.from_checkpoint(_checkpoint(tmp_path, "actor", evil))
    junk = tmp_path / "junk.pt"
    torch.save({"format": "something-else"}, junk)
    with pytest.raises(ValueError, match="expected format"):
        PolicyPlanner.from_checkpoint(junk)


def test_policy__greedy_through_the_logits_acts_as_the_actor_does():
    # The greedy fast path (argmax of the masked logits) must pick the actor's own
    # deterministic action at every step (the shipped cleaner on the smoke rooms).
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from components.env.maps.suites import suite_rooms
    fast = PolicyPlanner.from_shipped(PlannerContext(), "cleaner")
    assert fast._greedy is not None
    slow = PolicyPlanner(fast.net, fast.make_transforms, mode="greedy")
    slow._greedy = None
    env = fast.wrap_env(CleaningEnv(list(suite_rooms("smoke")), 16, max_steps=400, seed=3, start="random"))
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(60):
            action = fast(td.clone())["action"]
            assert torch.equal(action, slow(td.clone())["action"])
            td = env.step(td.set("action", action)).get("next")


def test_policy__a_full_map_policy_does_not_fit_a_sensor_env_and_says_so():
    # The shipped cleaner reads the full map; with a range sensor its coarse maps gain an
    # unknown channel, and the shipped online cleaner is the other way round.
    room = load_room("kitchen12x8")
    full, online = (PolicyPlanner.from_shipped(PlannerContext(), n) for n in ("cleaner", "cleaner_online"))
    plain, sensed = CleaningEnv(room, 1), CleaningEnv(room, 1, sensor_radius=4)
    assert full.fits(plain) and not full.fits(sensed)
    assert online.fits(sensed) and not online.fits(plain)
    with pytest.raises(ValueError, match="trained on, got .*env.sensor"):
        online.wrap_env(plain)
