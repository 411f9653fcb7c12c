"""Collector workers (``train.collector=sync|async``): their batches, their weights, their deaths."""

from __future__ import annotations

import time

import pytest
import torch

from components.training.collectors.parallel import CollectorFailed, ParallelConfig, worker_frames
from components.training.collectors.per_worker import worker_of
from components.training.collectors.versioned_policy import VERSION_KEY
from components.training.collectors.worker_tag import WORKER_KEY
from components.training.loop import LoopConfig, train_loop
from pipeline.train.workers import start_collection, worker_envs, worker_seed
from tests.training.collectors.helpers import force_action, learner, tiny_settings, workers_acting_on


def test_parallel__sync_batch_joins_every_worker_rows_on_the_latest_weights(tmp_path):
    settings = tiny_settings(tmp_path, "train.collector=sync", "train.workers=2")
    _, trainer, _ = learner(settings)
    collection = start_collection(settings, trainer)
    try:
        batches = iter(collection)
        first = next(batches)
        assert first.batch_size == torch.Size([8, 16])  # as the single collector's [n_envs, T]
        assert first[WORKER_KEY][:4].eq(0).all() and first[WORKER_KEY][4:].eq(1).all()
        assert worker_of(first) is None  # one batch of both workers' rows
        assert first["action"].unique().numel() > 1
        force_action(trainer, 3)
        second = next(batches)  # the update is done: version 1 went to both workers first
        assert second[VERSION_KEY].eq(1).all() and second["action"].eq(3).all()
        assert collection.metrics["collect/policy_lag_mean"] == 0.0
    finally:
        collection.shutdown()


def test_parallel__async_trains_with_per_worker_holds_acts_on_sent_weights_and_dies_in_one_line(tmp_path):
    settings = tiny_settings(tmp_path, "train.collector=async", "train.workers=2")
    env, trainer, elite = learner(settings)
    assert elite is not None  # variant=all learns from the elite set
    collection = start_collection(settings, trainer)
    try:
        logged: list[dict] = []
        state = train_loop(env, trainer, LoopConfig(frames=1024, eval_every=0, progress=False, episodes=None),
                           elite=elite, collector=collection, on_metrics=lambda m, f: logged.append(m))
        assert state.frames == 1024 and state.iteration == 8 and state.episodes > 0
        assert all(m["collect/policy_lag_max"] >= m["collect/policy_lag_mean"] >= 0 for m in logged)
        assert {m["collect/worker"] for m in logged} == {0.0, 1.0}
        assert elite.held == 0 and elite.episodes_kept == 0, "async batches go to each worker's own hold"

        batches = iter(collection)
        first = next(batches)
        assert first.batch_size == torch.Size([4, 32])  # half the rows, the whole batch's frames
        assert first["action"].unique().numel() > 1
        force_action(trainer, 3)
        sent = int(collection.policy.version) + 1  # the version the next request sends
        fresh_from = workers_acting_on(batches, collection, sent, 3)
        assert fresh_from == {0, 1}, "both workers received the new weights"

        collection.collector.procs[1].kill()
        start = time.perf_counter()
        with pytest.raises(CollectorFailed) as failed:
            for _ in range(20):
                next(batches)
        assert time.perf_counter() - start < 30, "a dead worker is found, not waited for"
    finally:
        collection.shutdown()
    message = str(failed.value)
    assert "\n" not in message and "worker 1" in message and "checkpoint resumes it" in message


def test_parallel__workers_get_their_own_seeds_and_share_of_rows(tmp_path):
    settings = tiny_settings(tmp_path, "train.collector=async", "train.workers=4")
    envs = worker_envs(settings)
    assert [e.n_envs for e in envs] == [2, 2, 2, 2] and [e.worker for e in envs] == [0, 1, 2, 3]
    seeds = {e.seed for e in envs} | {settings.seed, settings.seed + 1}
    assert len(seeds) == 6
    assert worker_seed(0, 1, 0) != worker_seed(0, 1, 4096), "a resumed run collects new episodes"
    assert worker_frames(ParallelConfig("sync", 4), 128) == 32 and worker_frames(ParallelConfig("async", 4), 128) == 128
    with pytest.raises(ValueError, match="expected a multiple of the 3 workers"):
        worker_frames(ParallelConfig("sync", 3), 128)
