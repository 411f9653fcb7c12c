"""What the MLflow UI shows first: experiment descriptions, no empty Default, the runs tables' columns, --help."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from urllib.parse import parse_qs

from mlflow.tracking import MlflowClient

from components.tracking.evaluation_runs import log_evaluation
from components.tracking.study_runs import StudyRuns
from components.tracking.tags import COLUMNS_TAG, NOTE_TAG
from components.tracking.views import EXPERIMENT_KIND_TAG, SHARED_VIEW_PREFIX
from pipeline.ui import links

ROOT = Path(__file__).resolve().parents[2]
DOC = {"map": "empty5x5", "height": 5, "width": 5, "lower_bound_m": 12.0, "speed_mps": 0.3, "turn_s": 0.5,
       "planners": [{"planner": "zigzag", "episodes": 1, "cleaned_all": 1.0, "coverage": 1.0, "steps": 24.0,
                     "distance_m": 12.0, "rotations": 8.0, "collisions": 0.0, "revisits": 0.0, "capped": 0,
                     "cleaning_time_s": 44.0, "paper_return": -28.0}]}


def test_experiments__each_says_what_it_holds_and_the_empty_default_is_gone(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    runs = StudyRuns(uri, "cleaning-robot-ablation", study="ablation")
    log_evaluation(uri, "cleaning-robot-evaluate", DOC, name="evaluate-empty5x5-s0")
    client = MlflowClient(tracking_uri=uri)
    shown = {e.name: e for e in client.search_experiments()}  # active experiments: what the UI lists
    assert set(shown) == {"cleaning-robot-ablation", "cleaning-robot-evaluate"}  # no empty "Default"
    study, evaluate = shown["cleaning-robot-ablation"], shown["cleaning-robot-evaluate"]
    assert study.tags[EXPERIMENT_KIND_TAG] == "study" and evaluate.tags[EXPERIMENT_KIND_TAG] == "evaluate"
    assert study.tags[NOTE_TAG].startswith("`study=ablation`: the parent run `study-ablation` holds the answer")
    assert "Which planner cleans room X best" in evaluate.tags[NOTE_TAG]
    client.set_experiment_tag(runs.experiment_id, NOTE_TAG, "my own words")
    StudyRuns(uri, "cleaning-robot-ablation", study="ablation")  # a description someone wrote is kept
    assert client.get_experiment(runs.experiment_id).tags[NOTE_TAG] == "my own words"


def test_experiments__a_default_that_holds_runs_is_kept(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    client = MlflowClient(tracking_uri=uri)
    client.create_run("0", run_name="someone's own")
    StudyRuns(uri, "cleaning-robot-shaping", study="shaping")
    assert client.get_experiment("0").lifecycle_stage == "active"


def test_ui_links__open_runs_tables_on_a_view_with_the_objective_and_the_papers_quantities(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    runs = StudyRuns(uri, "cleaning-robot-shaping", study="shaping")
    parent = runs.start_parent("shaping", {})
    runs.set_tags(parent, {COLUMNS_TAG: json.dumps(["params.`shaping.base`"])})
    log_evaluation(uri, "cleaning-robot-evaluate", DOC, name="evaluate-empty5x5-s0")
    found = dict(links(uri, "http://host:1/"))
    client = MlflowClient(tracking_uri=uri)
    for what, kind in (("cleaning-robot-shaping: training runs, best first", "study"),
                       ("cleaning-robot-evaluate: runs table", "evaluate")):
        address = found[what]
        query = parse_qs(address.split("?", 1)[1])
        assert query["workflowType"] == ["machine_learning"] and list(query) == ["viewStateShareKey", "workflowType"]
        exp = client.get_experiment(address.split("/experiments/")[1].split("/")[0])
        view = json.loads(exp.tags[SHARED_VIEW_PREFIX + query["viewStateShareKey"][0]])
        columns = view["selectedColumns"]
        assert "attributes.`Source`" not in columns and "attributes.`Duration`" in columns
        if kind == "study":
            assert view["selectedColumns"][:3] == ["metrics.`study/objective`", "metrics.`summary/solved`",
                                                   "metrics.`summary/frames_to_solve`"]
            assert "params.`shaping.base`" in view["selectedColumns"]
            assert view["searchFilter"] == "tags.study_role = 'train'"
            assert view["orderByKey"] == "metrics.`study/objective`"
        else:
            assert "metrics.`eval/coverage`" in view["selectedColumns"] and "tags.`planner`" in view["selectedColumns"]


def test_help__lists_the_studies_not_their_shared_keys(tmp_path):
    out = subprocess.run([sys.executable, "-m", "pipeline.run", "--help"], capture_output=True, text=True, cwd=tmp_path,
                         timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert out.returncode == 0, out.stderr[-2000:]
    [line] = [ln for ln in out.stdout.splitlines() if ln.startswith("study: ")]
    assert line == "study: ablation, algorithms, none, sensor_radius, shaping, sizes, table1"
