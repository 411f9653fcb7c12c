"""The metric queue of a training run against a real MLflow store: points reach the store only
after the checkpoint holding them, and a resume sends those a kill kept from arriving, once."""

from __future__ import annotations

from mlflow.tracking import MlflowClient

from components.tracking.mlflow_run import TrackedRun
from pipeline.train.metrics_queue import CheckpointedMetrics, stored_episodes


def test_metric_queue__a_checkpoint_outbox_is_sent_once_whatever_already_arrived(tmp_path):
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    run = TrackedRun(uri, "e", "r", system_metrics=False)
    queue = CheckpointedMetrics(run)
    queue.add({"perf/frames_per_s": 10.0, "train/episodes": 3.0}, 1024)
    queue.add({"episodes/episode_steps": 40.0}, 3, at=1024)
    client = MlflowClient(tracking_uri=uri)
    assert client.get_metric_history(run.run_id, "perf/frames_per_s") == []  # nothing sent on its own
    outbox = queue.outbox()
    queue.send()
    queue.add({"perf/frames_per_s": 11.0, "train/episodes": 5.0}, 2048)
    outbox_2 = queue.outbox()  # written with the next checkpoint, then the process is killed

    resumed = CheckpointedMetrics(run, skip_until=2048)
    assert resumed.replay(outbox + outbox_2) == 2  # only the points that never arrived
    assert resumed.replay(outbox + outbox_2) == 0
    assert [(m.step, m.value) for m in client.get_metric_history(run.run_id, "train/episodes")] == [
        (1024, 3.0), (2048, 5.0)]
    assert [m.step for m in client.get_metric_history(run.run_id, "episodes/episode_steps")] == [3]
    assert stored_episodes(run) == 5
    resumed.add({"perf/frames_per_s": 12.0}, 2048)  # at or below the checkpoint: already stored
    resumed.send()
    assert len(client.get_metric_history(run.run_id, "perf/frames_per_s")) == 2
    run.finish()
