"""The shipped learned cleaner: its weights load, and greedy actions clean living20 without a collision."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from components.env.env import CleaningEnv
from components.env.maps.rooms import load_room
from components.evaluation.runner import evaluate_planner
from components.planners.base import PlannerContext
from components.planners.policy import PolicyPlanner
from components.policies import shipped_policies, shipped_policy_path
from components.training.run_state.checkpoint import load_checkpoint

ROOT = Path(__file__).resolve().parents[2]


def cli(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})


def test_shipped_cleaner__is_small_and_carries_its_recipe():
    assert "cleaner" in shipped_policies()
    path = shipped_policy_path("cleaner")
    assert path.stat().st_size < 200 * 1024
    state = load_checkpoint(path)
    assert state["policy_spec"]["kind"] == "move_scorer"
    assert state["variant"]["name"] == "cleaner"


def test_shipped_cleaner__greedy_cleans_living20_with_no_collision():
    room = load_room("living20")
    policy = PolicyPlanner.from_shipped(PlannerContext(), "cleaner")
    result = evaluate_planner(policy, lambda n: CleaningEnv(room, n, max_steps=20 * room.reachable_tiles), 1)
    summary = result.summary()
    assert summary["cleaned_all"] == 1.0 and summary["capped"] == 0
    assert summary["collisions"] == 0
    assert summary["distance_m"] < 1.2 * room.lower_bound_m


def test_shipped_cleaner__unknown_name_lists_the_shipped_ones():
    with pytest.raises(ValueError, match=r"expected one of \['cleaner'"):
        shipped_policy_path("nope")


def test_cli__eval_planners_names_the_shipped_cleaner_without_a_checkpoint(tmp_path):
    out = tmp_path / "run"
    proc = cli(["task=evaluate", "env.map=kitchen12x8", "eval.planners=[cleaner,zigzag]",
                f"hydra.run.dir={out}", f"tracking.uri=sqlite:///{tmp_path}/mlflow.db"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((out / "results.json").read_text())
    cleaner = next(p for p in doc["planners"] if p["planner"] == "cleaner")
    assert cleaner["cleaned_all"] == 1.0 and cleaner["collisions"] == 0


def test_ship_policy__writes_a_slim_file_and_leaves_no_previous_copy(tmp_path):
    from pipeline.ship_policy import ship

    for _ in range(2):  # shipping over an older file
        path = ship(shipped_policy_path("cleaner"), "again", folder=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again.pt"]
    state = load_checkpoint(path)
    assert set(state["trainer"]) == {"actor"} and state["policy_spec"]["kind"] == "move_scorer"


@pytest.mark.parametrize("name", ["", "..", "../outside", "sub/dir", "-x", "a b"])
def test_ship_policy__refuses_a_name_that_is_not_a_plain_name_and_writes_nothing(tmp_path, name, capsys):
    from pipeline.ship_policy import POLICIES, main

    before = sorted(POLICIES.iterdir())
    assert main([str(shipped_policy_path("cleaner")), name]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"error: NAME: expected a plain name of letters, digits, '_' and '-' such as 'cleaner' (it becomes "
                   f"components/policies/NAME.pt and a registry name), got {name!r}")
    assert sorted(POLICIES.iterdir()) == before and not list(POLICIES.parent.glob("*.pt"))


def test_ship_policy__a_checkpoint_without_actor_weights_is_one_line(tmp_path, capsys):
    import torch

    from pipeline.ship_policy import main

    torch.save({"format": "cleaning-robot-checkpoint/1", "algo": "ppo", "trainer": 5}, tmp_path / "bad.pt")
    assert main([str(tmp_path / "bad.pt"), "x"]) == 2
    assert "expected a PPO training checkpoint with 'actor' weights" in capsys.readouterr().err
