"""``train.collector=ray``: TorchRL's Ray backend on a local Ray of 2 workers (``pip install -e '.[ray]'``)."""

from __future__ import annotations

import ray
import pytest

from components.training.loop import LoopConfig, train_loop
from pipeline.train.workers import start_collection
from tests.training.collectors.helpers import force_action, learner, tiny_settings, workers_acting_on


@pytest.fixture(scope="module")
def local_ray():
    """One small local Ray for the module: two CPUs' worth of actors, no dashboard."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray__two_workers_train_and_act_with_the_weights_sent(tmp_path, local_ray):
    settings = tiny_settings(tmp_path, "train.collector=ray", "train.workers=2")
    env, trainer, elite = learner(settings)
    collection = start_collection(settings, trainer)
    try:
        logged: list[dict] = []
        state = train_loop(env, trainer, LoopConfig(frames=512, eval_every=0, progress=False, episodes=None),
                           elite=elite, collector=collection, on_metrics=lambda m, f: logged.append(m))
        assert state.frames == 512 and {m["collect/worker"] for m in logged} == {0.0, 1.0}
        batches = iter(collection)
        before = next(batches)
        assert before["action"].unique().numel() > 1
        force_action(trainer, 3)
        sent = int(collection.policy.version) + 1  # the version the next request sends
        fresh_from = workers_acting_on(batches, collection, sent, 3)
        assert fresh_from == {0, 1}, "both Ray workers act with the weights sent after the update"
    finally:
        collection.shutdown()
    assert ray.is_initialized(), "a cluster the run joined stays up"
