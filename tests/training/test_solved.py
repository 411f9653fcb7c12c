"""What "solved" means, and the loop recording it with the defaults (no step target), stopping only when told."""

from __future__ import annotations

import pytest
import torch
from torchrl.envs import TransformedEnv

from components.env.env import CleaningEnv
from components.training.loop import LoopConfig, LoopState, bar_total, episodes_postfix, progress_postfix, train_loop
from components.training.ppo import PPOConfig, PPOTrainer
from components.training.reports.solved import first_solve, is_solved
from components.transforms.compose import make_transforms
from conftest import draw

#: A 1x3 corridor, start at the west end facing east: two moves east clean it.
CORRIDOR = draw("...", start=(0, 0), heading=0)
EAST = 0  # actions count counter-clockwise from east


def test_solved__every_room_cleaned_and_within_the_target_when_one_is_set():
    assert is_solved(1.0, 30.0, None)  # no target: cleaning every room is solved
    assert not is_solved(0.97, 20.0, None)  # one of the check's episodes did not clean its room
    assert is_solved(1.0, 26.0, 26) and not is_solved(1.0, 26.5, 26)
    assert not is_solved(1.0, None, 26)  # no steps known: not within a target
    checks = [[100, None, 0.5], [200, 30.0, 1.0], [300, 25.0, 0.9], [400, 25.5, 1.0], [500, 20.0, 1.0]]
    assert first_solve(checks, None) == 200 and first_solve(checks, 26) == 400 and first_solve(checks, 19) is None


def _eastward_trainer(env: TransformedEnv) -> PPOTrainer:
    """A PPO trainer whose argmax move is east whatever it sees (a learning rate too small to change that)."""
    trainer = PPOTrainer(env.observation_spec["observation"].shape[-1], env.action_spec,
                         PPOConfig(frames_per_batch=64, minibatch_size=64, epochs=1, lr=1e-9))
    last = [m for m in trainer.actor.modules() if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        last.bias.zero_()
        last.bias[EAST] = 50.0
    return trainer


def _run(target_steps: float | None, stop_when_solved: bool | None = None):
    env = TransformedEnv(CleaningEnv(CORRIDOR, 4, seed=0, max_steps=20, start="random"), make_transforms("all"))
    eval_env = TransformedEnv(CleaningEnv(CORRIDOR, 1, seed=1, max_steps=20), make_transforms("all"))
    config = LoopConfig(frames=256, eval_every=1, eval_max_steps=12, target_steps=target_steps,
                        stop_when_solved=stop_when_solved, progress=False)
    return train_loop(env, _eastward_trainer(env), config, eval_env=eval_env)


def test_loop__with_no_step_target_the_first_clean_check_is_the_solve_and_training_goes_on():
    state = _run(None)
    assert state.solved_at_frames == 64 and state.solved_at_s is not None  # the first check, after one batch
    assert state.frames == 256  # the whole budget: no target, no stop


@pytest.mark.parametrize("target, stop, solved, frames", [
    (2.0, None, 64, 64),  # a target is set: solved within it, and stopped there (the paper's literal reading)
    (2.0, False, 64, 256),  # train.stop_when_solved=false: recorded, and the budget trained out
    (1.0, None, None, 256),  # two steps are not within one
])
def test_loop__a_step_target_decides_the_solve_and_by_default_stops_the_run(target, stop, solved, frames):
    state = _run(target, stop)
    assert (state.solved_at_frames, state.frames) == (solved, frames)


def test_loop__the_progress_bar_shows_nothing_before_an_episode_has_ended():
    assert progress_postfix({}) == {}
    assert progress_postfix({"episode_steps": float("nan"), "cleaned_all": float("nan")}) == {}
    assert progress_postfix({"episode_steps": 23.04, "cleaned_all": 1.0}) == {"steps": "23.0", "cleaned": "1.00"}



def test_loop__the_progress_bar_ends_where_the_binding_budget_does():
    frames_only = LoopConfig(frames=4_000_000, episodes=None)
    assert bar_total(frames_only, LoopState(frames=800_000, episodes=10_000)) == 4_000_000
    paper = LoopConfig(frames=4_000_000, episodes=50_000)
    assert bar_total(paper, LoopState(frames=8_192, episodes=0)) == 4_000_000  # no episode ended: nothing to project
    # 1,400,832 frames for 50,000 episodes (the main job): projected from the first 10,000.
    assert bar_total(paper, LoopState(frames=280_000, episodes=10_000)) == 1_400_000
    assert bar_total(paper, LoopState(frames=3_999_000, episodes=1_000)) == 4_000_000  # frames bind first
    assert bar_total(paper, LoopState(frames=900, episodes=60_000)) == 900  # never below what is done
    assert episodes_postfix(paper, LoopState(episodes=12_345)) == {"episodes": "12,345/50,000"}
    assert episodes_postfix(frames_only, LoopState(episodes=12_345)) == {}
