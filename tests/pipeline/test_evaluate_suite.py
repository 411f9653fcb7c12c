"""``task=evaluate env.map=suite:<name>``: a row per room and planner, aggregates, a table, an MLflow run."""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from components.env.maps.suites import suite_rooms
from components.evaluation.reports.aggregate import AGGREGATE_FIELDS
from components.planners.greedy import GreedyPlanner
from pipeline.evaluate import evaluate_suite

ROOT = Path(__file__).resolve().parents[2]
PLANNER_FIELDS = ["planner", "episodes", "cleaned_all", "coverage", "steps", "distance_m", "rotations",
                  "collisions", "revisits", "capped", "cleaning_time_s", "paper_return", "t90_s", "t99_s", "t100_s",
                  "cleaning_time_vs_lane_tour"]


def test_cli__suite_writes_rows_aggregates_a_table_and_one_mlflow_run(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    env = dict(os.environ, CLEANING_ROBOTS_CACHE=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "pipeline.run", "task=evaluate", "env.map=suite:smoke",
                           "eval.planners=[zigzag,greedy]", f"hydra.run.dir={tmp_path / 'run'}",
                           f"tracking.uri={uri}"], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    rooms = suite_rooms("smoke")
    assert doc["suite"] == "smoke" and doc["complete"] and doc["planners"] == ["zigzag", "greedy"]
    assert [r["map"] for r in doc["rooms"]] == [m.name for m in rooms]
    for row, gmap in zip(doc["rooms"], rooms):
        assert row["lower_bound_m"] == gmap.lower_bound_m and row["max_steps"] == max(500, 50 * gmap.reachable_tiles)
        assert [p["planner"] for p in row["planners"]] == ["zigzag", "greedy"]
        assert all(list(p) == PLANNER_FIELDS and p["cleaned_all"] == 1.0 for p in row["planners"])
    zigzag, greedy = doc["aggregates"]
    assert list(zigzag) == list(AGGREGATE_FIELDS) and zigzag["rooms_cleaned"] == greedy["rooms_cleaned"] == 5
    assert zigzag["distance_vs_zigzag_median"] == 1.0 and greedy["distance_vs_bound_median"] >= 1.0
    with (tmp_path / "run" / "rooms.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == 2 * len(rooms)
    assert "suite:smoke: 5 rooms" in proc.stdout and "dist/zigzag med/p90" in proc.stdout
    client = MlflowClient(tracking_uri=uri)
    experiment = [e.experiment_id for e in client.search_experiments()]
    (run,) = client.search_runs(experiment, "tags.kind = 'suite'")
    assert run.data.tags["suite"] == "smoke" and run.info.status == "FINISHED"
    children = client.search_runs(experiment, f"tags.mlflow.parentRunId = '{run.info.run_id}'",
                                  order_by=["metrics.`suite/distance_vs_bound_median` ASC"])
    by_bound = sorted(doc["aggregates"], key=lambda a: a["distance_vs_bound_median"])
    assert [c.data.tags["planner"] for c in children] == [a["planner"] for a in by_bound]
    assert children[0].data.metrics["suite/rooms_cleaned"] == 5.0
    metrics = run.data.metrics
    assert metrics["suite/greedy/rooms_cleaned"] == 5.0
    assert metrics["suite/greedy/distance_vs_zigzag_p90"] == greedy["distance_vs_zigzag_p90"]
    # A metric per numeric field; a field with no value (no lane_tour ran: no price of not knowing) is none.
    logged = {k.split("/", 2)[2] for k in metrics if k.startswith("suite/zigzag/")}
    assert logged == {k for k, v in zigzag.items() if k != "planner" and v is not None}
    assert zigzag["cleaning_time_vs_lane_tour_median"] is None and zigzag["t90_s_median"] is not None
    assert {a.path for a in client.list_artifacts(run.info.run_id)} == {"results.json", "rooms.csv", "suite.png"}
    # The suite's run reads on its page (the aggregate table, rounded) and lasts as long as the evaluation did.
    note = run.data.tags["mlflow.note.content"]
    assert note.startswith("### suite:smoke: 5 rooms, 1 episode(s) a room and planner")
    assert f"| greedy | 5 | 5 | 0 | 0 | 100.0% | {greedy['distance_vs_bound_median']:.3f} / " in note
    played = sum(float(s) for s in re.findall(r"\[([0-9.]+) s\]", proc.stdout + proc.stderr))
    assert played > 0 and (run.info.end_time - run.info.start_time) / 1000 >= played
    assert "room 5/5 empty5x5" in proc.stderr + proc.stdout and "zigzag: 1 episodes" not in proc.stderr + proc.stdout


def test_evaluate_suite__without_hydra_first_rooms_with_a_fixed_cap_notes_missing_zigzag(tmp_path):
    lines: list[str] = []
    doc = evaluate_suite("suite:smoke", {"greedy": GreedyPlanner()}, max_rooms=2, max_steps=7, out_dir=tmp_path,
                         progress=lines.append)
    assert [r["map"] for r in doc["rooms"]] == [m.name for m in suite_rooms("smoke")[:2]]
    assert all(r["max_steps"] == 7 and r["planners"][0]["capped"] == 1 for r in doc["rooms"])
    (greedy,) = doc["aggregates"]
    assert greedy["rooms_cleaned"] == 0 and greedy["capped"] == 2 and greedy["distance_vs_zigzag_median"] is None
    assert any("zigzag is not among the planners" in n for n in doc["notes"])
    assert len(lines) == 2 and lines[0].startswith("room 1/2 gen-1000001000-6x6 (cap 7): greedy")
    assert json.loads((tmp_path / "results.json").read_text()) == doc


@pytest.mark.parametrize("overrides,message", [
    (["env.map=suite:nope"], r"unknown suite 'suite:nope'; expected suite:<name> with a name from \['builtin'"),
    (["env.map=suite:smoke", "eval.max_rooms=0"], "eval.max_rooms: expected a positive integer, got 0"),
    (["env.map=suite:smoke", "eval.planners=[astar]"], "unknown planner 'astar'"),
], ids=["unknown-suite", "bad-max-rooms", "bad-planner"])
def test_evaluate_task__suite_user_errors_are_the_kinds_run_reports_in_one_line(tmp_path, overrides, message):
    from pipeline.run import run_task
    from pipeline.run import USER_ERRORS

    with initialize_config_dir(config_dir=str(ROOT / "pipeline" / "conf"), version_base=None):
        cfg = compose(config_name="config", overrides=["task=evaluate", f"tracking.uri=sqlite:///{tmp_path}/m.db",
                                                       *overrides])
    with pytest.raises(USER_ERRORS, match=message):
        run_task(cfg)
    assert not (tmp_path / "m.db").exists()


def test_evaluate_suite__batched_rooms_give_the_numbers_of_one_room_at_a_time_each_at_its_own_cap():
    from components.planners.zigzag import ZigzagPlanner

    planners = {"zigzag": ZigzagPlanner(), "greedy": GreedyPlanner()}
    for cap in (None, lambda gmap: 3 * gmap.height):  # auto caps, and caps that cut most rooms short
        one_by_one = evaluate_suite("smoke", planners, max_steps=cap, progress=None)
        batched = evaluate_suite("smoke", planners, max_steps=cap, batched=True, progress=None)
        assert batched["rooms"] == one_by_one["rooms"] and batched["aggregates"] == one_by_one["aggregates"]
    cut = [p for room in batched["rooms"] for p in room["planners"] if p["capped"]]
    assert cut and all(p["steps"] == 3 * room["height"] for room in batched["rooms"] for p in room["planners"]
                       if p["capped"])

