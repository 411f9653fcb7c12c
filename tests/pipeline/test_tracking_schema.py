"""Every metric key of every run a user's study and main job create is a row of the metric schema (docs/mlflow.md)."""

from __future__ import annotations

import re
from pathlib import Path

from mlflow.tracking import MlflowClient

from components.env.maps.rooms import BUILTIN_ROOMS
from components.tracking.schema import EVAL_FIELDS

ROOT = Path(__file__).resolve().parents[2]


def readme_patterns() -> list[re.Pattern]:
    """The names of the metric schema table (``docs/mlflow.md``), as patterns (``losses/*``, ``eval/<same fields>``)."""
    text = (ROOT / "docs" / "mlflow.md").read_text()
    table = text.split("| metric | meaning | x-axis (Step) |", 1)[1].split("\n\n", 1)[0]
    patterns = []
    for line in table.splitlines()[2:]:
        for name in re.findall(r"`([^`]+)`", line.split("|")[1]):
            rx = re.escape(name).replace(re.escape("<same fields>"), "(" + "|".join(EVAL_FIELDS) + ")")
            rx = re.sub(r"<[a-z ]+>", "[a-z0-9_]+", rx.replace(r"\<", "<").replace(r"\>", ">"))
            patterns.append(re.compile(rx.replace(r"\*", "[a-z0-9_/]+") + "$"))
    assert len(patterns) > 20, table
    return patterns


def all_runs(client: MlflowClient) -> list:
    exps = [e.experiment_id for e in client.search_experiments()]
    return client.search_runs(exps, max_results=10000)


def test_schema__every_metric_of_every_run_is_in_the_readme_table_and_names_no_map(user_store):
    client = MlflowClient(tracking_uri=user_store.uri)
    patterns, runs = readme_patterns(), all_runs(client)
    kinds = {(r.data.tags.get("study_role") or r.data.tags.get("kind")) for r in runs}
    assert {"parent", "train", "room", "planner"} <= kinds  # a study, the main job and evaluations
    maps = set(BUILTIN_ROOMS)
    for run in runs:
        for key in run.data.metrics:
            assert any(p.match(key) for p in patterns), f"{run.info.run_name}: {key} is not in the schema of docs/mlflow.md"
            assert not any(m in key for m in maps), f"{run.info.run_name}: {key} names a map"


def test_schema__study_and_main_job_runs_share_names_and_say_nothing_false_when_unsolved(user_store):
    client = MlflowClient(tracking_uri=user_store.uri)
    train = [r for r in all_runs(client) if r.data.tags.get("kind") == "train"]
    study = [r for r in train if r.data.tags.get("study") == "ablation"]
    main = [r for r in train if "study" not in r.data.tags]
    assert len(study) == 4 and len(main) == 1
    zero = {k for k in main[0].data.metrics if k.startswith("zeroshot/")}
    ran = [r for r in study if r.data.tags["variant"] == "no_es"][0]
    own = {k for k in ran.data.metrics if k.startswith("zeroshot/")}
    assert {"zeroshot/coverage", "zeroshot/distance_m"} <= own <= zero  # one name a quantity, wherever logged
    for run in train:
        metrics = run.data.metrics
        if metrics["summary/solved"] == 0:  # an unsolved run has no frames to solve
            assert "summary/frames_to_solve" not in metrics and "summary/seconds_to_solve" not in metrics
        cleaned = {m.step: m.value for m in client.get_metric_history(run.info.run_id, "greedy/cleaned_all")}
        assert cleaned, run.info.run_name
        for point in client.get_metric_history(run.info.run_id, "greedy/steps"):
            assert cleaned[point.step] == 1.0  # steps only from a check that cleaned the map


def test_schema__tags_only_where_they_apply_and_rooms_by_their_names(user_store):
    client = MlflowClient(tracking_uri=user_store.uri)
    train = [r for r in all_runs(client) if r.data.tags.get("kind") == "train"]
    for run in train:  # shaping_base only on a variant that shapes its reward
        assert ("shaping_base" in run.data.tags) == (run.data.tags["variant"] not in ("original", "no_rs"))
    shaping = [r for r in train if r.data.tags.get("study") == "shaping"]
    assert len(shaping) == 4
    for run in shaping:  # the suite room was played from a temporary map file: the tag names the room
        assert re.fullmatch(r"gen-\d+-\d+x\d+", run.data.tags["zeroshot_map"]), run.data.tags["zeroshot_map"]
    # With the defaults no training run samples system metrics (MLflow would list them first on its page).
    assert not [k for r in train for k in r.data.metrics if k.startswith("system/")]
