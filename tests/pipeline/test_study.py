"""``study=shaping`` through the real command line: stored, tracked, continued, refused, failed."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import optuna
import pytest
from mlflow.tracking import MlflowClient

from cli_inprocess import run_cli
from pipeline.study.storage import open_storage

ROOT = Path(__file__).resolve().parents[2]


def cli(args: list[str], cwd: Path, timeout: float = 400) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, "PYTHONPATH": str(ROOT)})


def shaping_args(tiny, tmp: Path, **extra: str) -> list[str]:
    return ["study=shaping", "study.n_trials=2", "study.seeds=[0]", "study.zero_shot_map=empty5x5",
            "study.zero_shot_episodes=1", *tiny(tmp, **extra)]


def study_runs(tmp: Path, experiment: str = "cleaning-robot-shaping"):
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")
    runs = client.search_runs([client.get_experiment_by_name(experiment).experiment_id], max_results=1000)
    roles = {}
    for r in runs:
        roles.setdefault(r.data.tags.get("study_role", "train"), []).append(r)
    return roles


def test_study_cli__shaping_two_trials_tracked_then_continued_to_four(tmp_path, study_overrides):
    first = cli(shaping_args(study_overrides, tmp_path), tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    assert "study shaping: 2 complete, 0 pruned, 0 failed, 0 running, 0 waiting of 2 trials" in first.stdout
    study = optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db")
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.COMPLETE] * 2
    assert all(1.0 <= t.params["shaping.base"] <= 3.0 for t in study.trials)
    roles = study_runs(tmp_path)
    [parent] = roles["parent"]
    assert set(roles) == {"parent", "train"} and len(roles["train"]) == 2  # two levels: parent, then its runs
    assert {r.data.tags["mlflow.parentRunId"] for r in roles["train"]} == {parent.info.run_id}
    names = {f"shaping-R{t.params['shaping.base']:.3g}-s0" for t in study.trials}
    assert {r.info.run_name for r in roles["train"]} == names  # named by what varies
    for r in roles["train"]:
        assert r.info.status == "FINISHED" and r.data.tags["trial_name"] == r.info.run_name
        assert {"study/objective", "study/frames_share", "zeroshot/coverage", "summary/solved"} <= set(r.data.metrics)
        assert not [k for k in r.data.metrics if "empty5x5" in k or k.startswith("zero_shot")]
        assert 1.0 <= float(r.data.params["shaping.base"]) <= 3.0
    # The answer, said once and shown the same everywhere: the printed summary, the parent's description and
    # tags, its metrics (the answer's numbers, nothing else) and the Optuna study's user attributes.
    answer = study.user_attrs["answer"]
    assert parent.data.tags["answer"] == answer and answer in first.stdout
    assert set(parent.data.metrics) == {f"answer/objective/{n}/{s}" for t in study.trials
                                        for n in [f"{t.params['shaping.base']:.3g}_trial_{t.number}".replace(".", "_")]
                                        for s in ("mean", "low", "high")}
    # One seed each: no spread to judge a gap by, so never a "best" (tiny budgets often tie exactly).
    assert study.user_attrs["rankings"][0]["verdict"] in ("tie", "no clear winner")
    note = parent.data.tags["mlflow.note.content"]
    assert f"**{answer}**" in note and all(f"  {line}\n" in first.stdout for line in study.user_attrs["ranking"])
    assert "| trial | state | objective | frames to solve | solved seeds | zero-shot coverage (empty5x5) |" in note
    assert all(f"| {name} | COMPLETE |" in note for name in names)
    assert "Best is trial" not in first.stderr  # Optuna's own line names one trial as if it were the answer
    assert f"({parent.data.tags['study.compare_url']})" in note and "#/compare-runs?runs=" in note
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    exp = client.get_experiment_by_name("cleaning-robot-shaping")
    assert exp.artifact_location == (tmp_path / "mlartifacts" / "cleaning-robot-shaping").as_uri()
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
    artefacts = {a.path for a in client.list_artifacts(parent.info.run_id)}
    assert {"optuna", "figures", "trials.csv", "study.json"} <= artefacts
    plots = {a.path for a in client.list_artifacts(parent.info.run_id, "optuna")}
    assert {"optuna/history.png", "optuna/slice.png"} <= plots
    assert "figures/shaping_R.png" in {a.path for a in client.list_artifacts(parent.info.run_id, "figures")}
    stored = tmp_path / "mlartifacts" / "cleaning-robot-shaping" / parent.info.run_id / "artifacts"
    assert (stored / "study.json").is_file()

    again = cli(shaping_args(study_overrides, tmp_path), tmp_path)  # the same command continues the same study
    assert again.returncode == 0, again.stderr[-3000:]
    study = optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db")
    assert [t.number for t in study.trials] == [0, 1, 2, 3]
    assert all(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials)
    assert len({t.params["shaping.base"] for t in study.trials}) == 4
    roles = study_runs(tmp_path)
    assert len(roles["parent"]) == 1 and len(roles["train"]) == 4
    assert sorted(int(r.data.tags["trial"]) for r in roles["train"]) == [0, 1, 2, 3]
    assert {t.user_attrs["run_id"] for t in study.trials} == {r.info.run_id for r in roles["train"]}
    assert roles["parent"][0].data.tags["mlflow.note.content"].count(" | COMPLETE | ") == 4

    # Another budget is another study: refused in one line naming the difference and the key that starts one.
    # (In this process: a refusal needs no interpreter of its own.)
    code, err = run_cli(shaping_args(study_overrides, tmp_path, **{"train.frames": "3072"}), tmp_path)
    assert code == 2 and len(err.strip().splitlines()) == 1, err[-2000:]
    assert "train.frames: 2048 -> 3072" in err and "study.name=shaping-2 starts a new study" in err
    assert len(optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db").trials) == 4


@pytest.mark.parametrize("arg, message", [
    ("study=foo", "error: study: expected one of ['ablation', 'algorithms', 'none', 'sensor_radius', 'shaping', 'sizes', 'table1'], "
                  "got 'foo'"),
    ("study.storage=mysql://x", "error: study.storage: expected sqlite:///FILE or postgresql://"),
])
def test_study_cli__bad_input_is_refused_in_one_line(tmp_path, study_overrides, arg, message):
    code, err = run_cli(["study=shaping", *study_overrides(tmp_path), arg], tmp_path)
    assert code == 2
    assert err.strip().startswith(message) and len(err.strip().splitlines()) == 1, err[-2000:]


def test_study__diverging_trials_are_recorded_failed_and_the_study_goes_on(run_study, tmp_path):
    # A NaN turn reward makes the returns, then PPO's loss, non-finite: the run diverges.
    doc, study = run_study("shaping", **{"study.n_trials": "2", "study.seeds": "[0]", "study.zero_shot_map": "null",
                                         "variant": "no_es", "env.rewards.per_turn": "nan"})
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.FAIL] * 2
    # Caught at the loss (TrainingDiverged) or, when NaN weights come first, where the policy samples.
    assert all("non-finite loss" in t.user_attrs["error"] or "nan" in t.user_attrs["error"] for t in study.trials)
    assert doc["failed"] == 2 and doc["complete"] == 0
    roles = study_runs(tmp_path)
    assert [r.info.status for r in roles["train"]] == ["FAILED", "FAILED"]
    assert all("nan" in r.data.tags["error"] or "non-finite" in r.data.tags["error"] for r in roles["train"])
    note = roles["parent"][0].data.tags["mlflow.note.content"]
    assert "2 trials (0 complete, 0 running, 2 failed" in note and note.count(" | FAIL | ") == 2


def test_study__a_dead_workers_trial_is_failed_and_retried_with_its_parameters(run_study, tmp_path, caplog):
    from omegaconf import OmegaConf

    from components.tracking.study_runs import StudyRuns
    from pipeline.study.task import PARENT_ATTR
    settings = OmegaConf.create({"storage": f"sqlite:///{tmp_path}/optuna.db", "heartbeat_s": 1, "grace_s": 2,
                                 "max_retry": 2})
    storage = open_storage(settings)
    study = optuna.create_study(study_name="shaping", storage=storage)
    dead = study.ask({"shaping.base": optuna.distributions.FloatDistribution(1.0, 3.0)})
    storage.record_heartbeat(dead._trial_id)  # a worker that beat once, then died (kill -9)
    # ... in the middle of its training run, under the study's parent run.
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    runs = StudyRuns(uri, "cleaning-robot-shaping")
    parent = runs.start_parent("shaping", {})
    study.set_user_attr(PARENT_ATTR, {uri: parent})
    orphan = runs.client.create_run(runs.experiment_id, run_name="shaping-R2-s0",
                                    tags={"mlflow.parentRunId": parent, "trial": str(dead.number),
                                          "study_role": "train", "study": "shaping"}).info.run_id
    time.sleep(3)
    with caplog.at_level("WARNING", logger="pipeline.study.stale"):
        doc, _ = run_study("shaping", **{"study.n_trials": "1", "study.seeds": "[0]", "study.zero_shot_map": "null",
                                         "study.heartbeat_s": "1", "study.grace_s": "2"})
    study = optuna.load_study(study_name="shaping", storage=f"sqlite:///{tmp_path}/optuna.db")
    first, retry = study.trials
    assert first.state == optuna.trial.TrialState.FAIL and retry.state == optuna.trial.TrialState.COMPLETE
    assert retry.params == first.params and retry.system_attrs["failed_trial"] == first.number
    ended = runs.client.get_run(orphan)
    assert ended.info.status == "FAILED" and ended.data.tags["retried_as"] == f"trial {retry.number}"
    [line] = [r.getMessage() for r in caplog.records if r.name == "pipeline.study.stale"]
    assert "trial 0" in line and "no heartbeat" in line and "1 MLflow run(s) ended FAILED" in line
    assert f"retried as trial {retry.number}" in line
    assert doc["failed"] == 1 and doc["complete"] == 1 and doc["running"] == 0
    note = runs.client.get_run(parent).data.tags["mlflow.note.content"]
    assert "(retry of 0) | COMPLETE |" in note and " | FAIL | " in note


def test_study_alias__task_study_is_study_shaping_unless_a_study_is_named():
    from pipeline.settings.command_line import study_alias
    assert study_alias(["task=study", "seed=1"]) == ["seed=1", "study=shaping"]
    assert study_alias(["task=study", "study=ablation"]) == ["study=ablation"]
    assert study_alias(["task=train"]) == ["task=train"]
