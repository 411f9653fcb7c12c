"""Evaluation runs say where they come from and how many episodes each number averages."""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

#: One worker builds the shared user store (a session fixture) for every test that reads it.
pytestmark = pytest.mark.xdist_group("user_store")


def test_evaluation_runs__baselines_and_task_evaluate_are_told_apart_by_name_source_and_episodes(user_store):
    client = MlflowClient(tracking_uri=user_store.uri)
    exp = client.get_experiment_by_name("cleaning-robot-evaluate")
    runs = client.search_runs([exp.experiment_id], "tags.planner = 'random' and tags.map = 'empty5x5'")
    got = {r.info.run_name: (r.data.tags["source"], r.data.tags["episodes"]) for r in runs}
    # The main job averaged 2 episodes (train.eval_episodes), task=evaluate 1 (eval.episodes).
    assert got == {"baselines-random-empty5x5": ("baselines", "2"), "evaluate-random-empty5x5": ("evaluate", "1")}
    rooms = {client.get_run(r.data.tags["mlflow.parentRunId"]).info.run_name for r in runs}
    assert rooms == {"baselines-empty5x5-s0", "evaluate-empty5x5-s0"}
