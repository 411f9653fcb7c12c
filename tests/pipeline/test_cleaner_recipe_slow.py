"""Slow: +experiment=cleaner from scratch reproduces the shipped policy's quality (most targets)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from components.planners.base import PlannerContext
from components.planners.sweeps.boustrophedon import BoustrophedonPlanner
from components.planners.policy import PolicyPlanner
from components.planners.zigzag import ZigzagPlanner
from pipeline.evaluate import evaluate_suite

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.timeout(3600)
def test_cleaner_recipe__from_scratch_reaches_most_targets_on_unseen_rooms(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "pipeline.run", "+experiment=cleaner", "train.progress=false",
                           f"tracking.uri=sqlite:///{tmp_path}/mlflow.db", f"train.checkpoint_dir={tmp_path}/ckpt",
                           f"hydra.run.dir={tmp_path}/run"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=3300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert doc["train"]["wall_s"] <= 1800
    policy = PolicyPlanner.from_checkpoint(doc["train"]["checkpoint"])
    # The whole suite, as the targets are defined (100 generated and the built-in
    # rooms): the distance targets are met by thin margins, and its first 40 rooms alone
    # are harder than the median room (0.961x Zigzag's distance there, 0.946x on all 108).
    suite = evaluate_suite("test", {"policy": policy, "zigzag": ZigzagPlanner(),
                                    "boustrophedon": BoustrophedonPlanner.from_context(PlannerContext())},
                           progress=None, batched=True)
    agg = {a["planner"]: a for a in suite["aggregates"]}["policy"]
    # Never negotiable: every room cleaned by argmax, no cap reached, no collision.
    assert agg["rooms_cleaned"] == agg["rooms"] and agg["capped"] == 0 and agg["collisions"] == 0
    per_room = [{p["planner"]: p for p in room["planners"]} for room in suite["rooms"]]
    vs_bcd = sorted(r["policy"]["distance_m"] / r["boustrophedon"]["distance_m"] for r in per_room)
    targets = [agg["distance_vs_zigzag_median"] <= 0.95, agg["rotations_vs_zigzag_median"] <= 1.0,
               agg["distance_vs_bound_median"] <= 1.15, vs_bcd[len(vs_bcd) // 2] <= 1.0]
    # With the three above, 5 of the 7 quality targets ("most").
    assert sum(targets) >= 2, (agg, vs_bcd[len(vs_bcd) // 2])
