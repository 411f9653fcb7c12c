"""What the MLflow UI shows, read back through ``MlflowClient``: schema, names, tags, files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import mlflow
import pytest
from hydra import compose, initialize_config_dir
from hydra.core.hydra_config import HydraConfig
from mlflow.tracking import MlflowClient

from components.tracking.schema import names
from components.tracking.store import artifact_location
from pipeline.run import run_task

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "pipeline" / "conf"
KEY = "ppo-all-empty5x5-s0"


def tiny(tmp: Path, run: str, **extra: str) -> list[str]:
    args = {  # the empty room with a fixed start and a frame budget, whatever the defaults are
        "env.map": "empty5x5", "env.start": "fixed", "train.episodes": "null",
        "env.n_envs": "8", "env.max_steps": "60", "train.frames": "1024", "algo.config.frames_per_batch": "1024",
        "train.eval_maps": "[empty5x5]", "train.eval_planners": "[zigzag]", "train.eval_episodes": "1",
        "train.eval_every": "1", "train.progress": "false", "train.target_steps": "null",
        "tracking.uri": f"sqlite:///{tmp}/mlflow.db", "tracking.system_metrics": "false",
        "train.checkpoint_dir": str(tmp / "ckpt"), "hydra.run.dir": str(tmp / run),
        "tracking.register_untrained": "true",  # 1024 frames learn nothing; the registry is tested all the same
        "eval.max_steps": "100",  # zero-shot episodes of an untrained policy end here, not at the room's cap
    }
    args.update(extra)
    return [f"{k}={v}" for k, v in args.items()]


def compose_run(overrides: list[str]) -> dict:
    with initialize_config_dir(config_dir=str(CONF), version_base=None):
        cfg = compose("config", overrides=overrides, return_hydra_config=True)
    HydraConfig.instance().set_config(cfg)
    try:
        return run_task(cfg)
    finally:
        mlflow.end_run()
        HydraConfig.instance().cfg = None  # no Hydra run leaks into later tests


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    """Two training runs of one run key (the first evaluated on two maps), one evaluation."""
    tmp = tmp_path_factory.mktemp("store")
    first = compose_run(tiny(tmp, "one", **{"train.eval_maps": "[empty5x5,kitchen12x8]"}))
    second = compose_run(tiny(tmp, "two"))
    compose_run(tiny(tmp, "eval", **{"task": "evaluate", "env.map": "kitchen12x8",
                                     "eval.planners": "[random,zigzag,greedy]"}))
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp}/mlflow.db")
    return tmp, client, first, second


def train_runs(client: MlflowClient) -> list:
    exp = client.get_experiment_by_name("cleaning-robot")
    return client.search_runs([exp.experiment_id], "tags.kind = 'train'",
                              order_by=["attributes.start_time ASC"])


def test_tracking__train_runs_share_one_schema_of_metrics_params_and_tags(store):
    _, client, _, _ = store
    runs = train_runs(client)
    assert [r.info.run_name for r in runs] == [KEY, f"{KEY}-r2"]  # unique names
    for run in runs:
        metrics, params, tags = run.data.metrics, run.data.params, run.data.tags
        for key in ("train/episode_steps", "train/return", "train/episodes", "greedy/cleaned_all", "greedy/coverage",
                    "perf/frames_per_s", "summary/solved", "summary/frames", "summary/wall_s", *names("zeroshot/")):
            assert key in metrics, key
        assert not [k for k in metrics if "empty5x5" in k or k.startswith("eval/")]  # no map in a key, no copies
        # Unsolved: no frames to solve (the frames trained are summary/frames), no capped greedy steps.
        assert metrics["summary/solved"] == 0 and metrics["summary/frames"] == 1024
        assert "summary/frames_to_solve" not in metrics and "summary/seconds_to_solve" not in metrics
        assert metrics["zeroshot/distance_vs_zigzag"] == pytest.approx(
            metrics["zeroshot/distance_m"] / client.get_run(tags["baseline.empty5x5.zigzag"]).data.metrics[
                "eval/distance_m"])
        assert params["variant.tl.window"] == "3" and params["variant.dnut.metric"] == "path"
        assert params["variant.transforms"] == "tl+dnut+rs+es" and params["shaping.base"] == "1.5"
        assert "variant.rs.base" not in params  # shown once, as shaping.base
        assert params["shaping.streak_source"] == "tile" and "variant.rs.streak_source" not in params
        assert not [k for k in params if "_target_" in k or "_partial_" in k or k.startswith(("tracking.", "eval.",
                                                                                              "study."))]
        assert {"train.resume", "train.progress", "train.checkpoint_dir"}.isdisjoint(params)
        assert tags["variant"] == "all" and tags["algo"] == "ppo" and tags["map"] == "empty5x5"
        assert tags["zeroshot_map"] == "empty5x5" and tags["run_key"] == KEY
        note = tags["mlflow.note.content"]
        assert "Baselines: [zigzag on empty5x5](#/experiments/" in note
        # The run reads on its page: solved or not, then Table I on its zero-shot room, a row per planner under
        # the console's name (the policy is "policy", as its zeroshot/* metrics), collisions and time included.
        assert note.startswith("**Not solved** in 1,024 frames: no greedy check cleaned every training room.")
        assert "| planner | paper's row | cleaned | coverage | distance m | rotations | collisions | time s |" in note
        rows = [line.split(" | ")[0].lstrip("| ") for line in note.splitlines() if line.startswith("| ") and "%" in line]
        assert rows == ["policy", "policy_sample", "zigzag"]
        assert f"| {metrics['zeroshot/distance_m']:,.1f} | {metrics['zeroshot/rotations']:,.1f} | " in note
    # The baseline is logged once and linked from both runs.
    assert runs[0].data.tags["baseline.empty5x5.zigzag"] == runs[1].data.tags["baseline.empty5x5.zigzag"]
    history = client.get_metric_history(runs[0].info.run_id, "episodes/episode_steps")
    assert [m.step for m in history] == [int(runs[0].data.metrics["train/episodes"])]


def test_tracking__two_runs_of_one_name_keep_separate_checkpoints(store):
    tmp, client, first, second = store
    runs = train_runs(client)
    paths = [Path(doc["train"]["checkpoint"]) for doc in (first, second)]
    assert paths[0] != paths[1] and all(p.is_file() for p in paths)
    for path, run in zip(paths, runs):
        assert path == tmp / "ckpt" / KEY / run.info.run_id / "last.pt"
        assert run.data.tags["checkpoint"] == str(path)


def test_tracking__pictures_of_two_maps_both_arrive_in_their_own_folders(store):
    _, client, first, _ = store
    run = train_runs(client)[0]
    for room in ("empty5x5", "kitchen12x8"):
        files = {a.path for a in client.list_artifacts(run.info.run_id, f"pictures/{room}")}
        assert {f"pictures/{room}/path_policy.png", f"pictures/{room}/episode_policy.gif"} <= files, room
    [child] = client.search_runs([run.info.experiment_id], f"tags.`mlflow.parentRunId` = '{run.info.run_id}'")
    assert child.data.tags["kind"] == "zeroshot" and child.data.tags["map"] == "kitchen12x8"
    assert "zeroshot/coverage" in child.data.metrics
    # The room's run lasts its evaluation: it began before the pictures drawn after the episodes.
    # (A file system that keeps whole seconds only is compared in whole seconds.)
    written = (store[0] / "one" / "kitchen12x8" / "episode_policy.gif").stat().st_mtime_ns // 1_000_000
    grain = 1 if written % 1000 else 1000
    assert child.info.start_time // grain * grain <= written <= child.info.end_time
    assert [d["map"] for d in first["evaluations"]] == ["empty5x5", "kitchen12x8"]
    tables = {a.path for a in client.list_artifacts(run.info.run_id, "table_i")}
    assert {"table_i/table_i.md", "table_i/table_i.csv", "table_i/table_i.png"} <= tables


def test_tracking__the_policy_is_registered_by_variant_with_tags_and_an_input_example(store):
    _, client, _, _ = store
    versions = client.search_model_versions("name = 'cleaning-robot-ppo-all'")
    assert len(versions) == 2
    tags = versions[0].tags
    assert tags["variant"] == "all" and tags["algo"] == "ppo" and tags["training_map"] == "empty5x5"
    assert tags["observation_size"] == "19" and "float32 [B, 19]" in versions[0].description
    mlflow.set_tracking_uri(client.tracking_uri)
    model = mlflow.pytorch.load_model("models:/cleaning-robot-ppo-all/latest")
    assert model(__import__("torch").zeros(2, 19)).shape == (2, 8)


def test_tracking__evaluate_logs_a_room_run_with_a_child_per_planner(store):
    _, client, _, _ = store
    exp = client.get_experiment_by_name("cleaning-robot-evaluate")
    children = client.search_runs([exp.experiment_id], "tags.map = 'kitchen12x8' and tags.kind = 'planner'",
                                  order_by=["metrics.`eval/distance_m` ASC"])
    assert {r.data.tags["planner"] for r in children} == {"random", "zigzag", "greedy"}
    distances = [r.data.metrics["eval/distance_m"] for r in children]
    assert distances == sorted(distances) and len(set(distances)) == 3  # the sort ranks the planners
    parent = client.get_run(children[0].data.tags["mlflow.parentRunId"])
    assert parent.info.run_name == "evaluate-kitchen12x8-s0" and parent.data.tags["kind"] == "room"
    assert parent.data.params["eval.planners"] == "['random', 'zigzag', 'greedy']"
    assert {"results.json", "pictures"} <= {a.path for a in client.list_artifacts(parent.info.run_id)}


def test_tracking__artefacts_live_beside_a_local_store(store):
    tmp, client, _, _ = store
    exp = client.get_experiment_by_name("cleaning-robot")
    assert exp.artifact_location == (tmp / "mlartifacts" / "cleaning-robot").as_uri()
    assert exp.tags["mlflow.experimentKind"] == "custom_model_development"  # what MLflow's own tools read
    assert artifact_location("sqlite:///x.db", "e", "/data/art") == "file:///data/art/e"
    assert artifact_location("http://host:5000", "e") is None


def test_train_cli__variant_original_skips_the_room_its_input_cannot_read_and_exits_0(tmp_path):
    args = tiny(tmp_path, "run", **{"variant": "original", "train.eval_maps": "[living20]"})
    proc = subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=tmp_path, capture_output=True,
                          text=True, timeout=300, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr[-3000:]
    [line] = [ln for ln in proc.stdout.splitlines() if ln.startswith("zero-shot: skipped")]
    assert "living20 (1200 inputs)" in line and "takes 75" in line and "empty5x5" in line
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path}/mlflow.db")
    [run] = train_runs(client)
    assert run.info.status == "FINISHED" and run.data.tags["zeroshot_map"] == "empty5x5"
    assert "zeroshot/coverage" in run.data.metrics and run.data.tags["zeroshot_skipped"] == line
    assert client.search_model_versions("name = 'cleaning-robot-ppo-original'")


def test_tracked_run__nests_under_an_active_parent_and_names_repeat_with_a_suffix(tmp_path):
    from components.tracking.mlflow_run import TrackedRun
    from components.tracking.store import RUN_KEY_TAG, unique_run_name

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    parent = TrackedRun(uri, "studies", "study-shaping")
    try:
        child = TrackedRun(uri, "studies", "trial-0", parent_run_id=parent.run_id)
        child.log_metrics({"perf/frames_per_s": 1.0}, step=1)
        child.finish()
        assert mlflow.active_run().info.run_id == parent.run_id  # the parent goes on
    finally:
        parent.finish()
    client = MlflowClient(tracking_uri=uri)
    assert client.get_run(child.run_id).data.tags["mlflow.parentRunId"] == parent.run_id
    assert client.get_run(parent.run_id).info.status == "FINISHED"
    exp = client.get_experiment_by_name("studies").experiment_id
    assert unique_run_name(client, exp, "k") == "k"
    for _ in range(2):
        client.set_terminated(client.create_run(exp, run_name=unique_run_name(client, exp, "k"),
                                                tags={RUN_KEY_TAG: "k"}).info.run_id)
    assert unique_run_name(client, exp, "k") == "k-r3"


def test_tracking__extra_tags_take_a_mapping_and_refuse_anything_else():
    from omegaconf import OmegaConf

    from pipeline.settings.errors import ConfigError
    from pipeline.settings.tracking import extra_tags
    assert extra_tags(OmegaConf.create({"study": "ablation", "trial": 3})) == {"study": "ablation", "trial": "3"}
    assert extra_tags(None) == {}
    with pytest.raises(ConfigError, match=r"tracking.tags: expected a mapping such as \{team: robots\}, got 'foo'"):
        extra_tags("foo")
