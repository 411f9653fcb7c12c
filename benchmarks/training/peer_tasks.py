"""The tasks of ``vs_peers.py``: what each trainer runs (one config), the stacks, a run's row."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

CONF = Path(__file__).resolve().parents[2] / "pipeline" / "conf"
#: Both trainers give up solving after this long (the main job's own train.max_seconds cap).
MAX_SECONDS = 120.0


@dataclass(frozen=True)
class Task:
    """One task: the config both trainers run and what is measured on it.

    Args:
        overrides: config overrides of both trainers.
        target_steps: solved = a greedy episode cleans the map within this many steps
            (given to both as ``train.target_steps``); None: no solve runs, frames/s alone.
        solve_frames: the budget of a run until solved.
        steady_frames: the fixed budget of a frames/s run.
        tiny: overrides added under ``--tiny`` (a few batches; no figures).
        tiny_frames: the budget of every run under ``--tiny``.
        masked: the peer masks its policy with the env's ``"action_mask"``
            (sb3-contrib's ``MaskablePPO``), and its logits come from the config's
            ``algo.config.networks`` actor; else SB3's ``PPO`` with ``"MlpPolicy"``.
        stacks: the ``STACKS`` that run it (``"this"`` first), in the order of an even seed.
    """

    overrides: tuple[str, ...]
    target_steps: int | None
    solve_frames: int
    steady_frames: int
    tiny: tuple[str, ...] = ()
    tiny_frames: int = 16384
    masked: bool = False
    stacks: tuple[str, ...] = ("this", "sb3")


#: The tasks. ``cleaner`` is the learned-cleaner recipe without its warm start, the actor learning at once.
TASKS: dict[str, Task] = {
    # The literal reading (empty5x5, fixed start, raw DNUT offset): what the peers' envs reproduce.
    "empty5x5": Task(("+experiment=paper_literal", f"train.max_seconds={MAX_SECONDS}"),
                     target_steps=26, solve_frames=1_000_000, steady_frames=400_000,
                     stacks=("this", "sb3", "sb3-numba", "cleanrl", "cleanrl-es")),
    "cleaner": Task(("+experiment=cleaner", "train.warm_start=null", "algo.config.critic_warmup=0"),
                    target_steps=None, solve_frames=0, steady_frames=500_000,
                    tiny=("env.n_envs=64", "algo.config.frames_per_batch=1024", "algo.config.minibatch_size=512",
                          "env.generator_bank=16"),
                    tiny_frames=3072, masked=True),
}
#: How SB3 reaches the env (config overrides): ``transforms``, the variant's TorchRL transform
#: stack that this project's trainer steps too (through ``components.peers``); ``numba``, the
#: peers' own env (``benchmarks/peers/env.py``).
SB3_ENVS = {"transforms": [], "numba": []}
#: The stack of ``--against-tree``: this project's trainer from another copy of the project.
BASE_STACK = "this-base"
#: Every stack a task may run: ``(trainer, env)``, the row's names (its group in the summary).
STACKS = {"this": ("this", "default"), "sb3": ("sb3", "transforms"), "sb3-numba": ("sb3", "numba"),
          "cleanrl": ("cleanrl", "numba"), "cleanrl-es": ("cleanrl-es", "numba")}


@dataclass(frozen=True)
class Plan:
    """A task as one invocation runs it: its config overrides and frame budgets."""

    task: Task
    overrides: list[str]
    solve_frames: int
    steady_frames: int

    @property
    def modes(self) -> tuple[str, ...]:
        return ("solve", "steady") if self.task.target_steps is not None else ("steady",)


def plan(task: Task, tiny: bool) -> Plan:
    """``task`` in full, or as the few batches of ``--tiny``."""
    overrides = [*task.overrides, *([] if task.target_steps is None else [f"train.target_steps={task.target_steps}"])]
    if tiny:
        return Plan(task, [*overrides, *task.tiny], task.tiny_frames, task.tiny_frames)
    return Plan(task, overrides, task.solve_frames, task.steady_frames)


def config(tmp: Path, seed: int, overrides: list[str]) -> DictConfig:
    base = [f"seed={seed}", "train.progress=false", f"tracking.uri=sqlite:///{tmp}/mlflow.db",
            f"train.checkpoint_dir={tmp}/ckpt"]
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        return compose("config", overrides=base + overrides)


def row(out: dict) -> dict:
    """``solved`` and the solve figures are None for a task without a target (no solve run)."""
    if "solve" not in out:
        return {"solved": None, "seconds_to_solve": None, "frames_to_solve": None,
                "frames_per_s": round(out["steady"][2], 1)}
    seconds, frames, _ = out["solve"]
    return {"solved": seconds is not None, "seconds_to_solve": None if seconds is None else round(seconds, 2),
            "frames_to_solve": frames, "frames_per_s": round(out["steady"][2], 1)}


