"""The collector workers of ``train.collector=sync|async|ray``: each builds its own env.

A worker process (or Ray actor) receives a :class:`WorkerEnv`, pickled, and calls it: the
variant's env over the run's maps with ``env.n_envs / train.workers`` rows, its own seed,
and a ``WorkerTag`` saying whose rows a batch holds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from torchrl.envs import EnvBase

from components.training.collectors.parallel import ParallelCollection, ParallelConfig
from components.training.collectors.versioned_policy import VersionedPolicy
from components.training.collectors.worker_tag import WorkerTag
from pipeline.build import make_env
from pipeline.settings.load import Settings


def worker_seed(seed: int, worker: int, frames: int) -> int:
    """Worker ``worker``'s env seed in a run of ``seed`` (re)started at ``frames``: apart from
    the learner's envs (``seed``, ``seed + 1``), from the other workers', and from the seeds
    before a resume (a resumed run must not collect the same episodes again)."""
    return int(np.random.SeedSequence([seed, worker + 1, frames]).generate_state(1)[0])


@dataclass(frozen=True)
class WorkerEnv:
    """A worker's env factory (picklable: the settings are frozen dataclasses)."""

    settings: Settings
    n_envs: int
    seed: int
    worker: int

    def __call__(self) -> EnvBase:
        env = make_env(self.settings, self.settings.maps, n_envs=self.n_envs, seed=self.seed)
        return env.append_transform(WorkerTag(self.worker))


def worker_envs(settings: Settings, frames: int = 0) -> list[WorkerEnv]:
    """One env factory per worker of ``settings.train.workers``, for a run (re)started at ``frames``."""
    workers = settings.train.workers
    bare = replace(settings, resume=None)  # a resume's lock and checkpoint stay with the learner
    return [WorkerEnv(bare, settings.env.n_envs // workers, worker_seed(settings.seed, k, frames), k)
            for k in range(workers)]


def parallel_config(settings: Settings) -> ParallelConfig:
    t = settings.train
    return ParallelConfig(mode=t.collector, workers=t.workers, ray_address=t.ray_address, ray_sync=t.ray_sync,
                          ray_cpus=t.ray_cpus)


def start_collection(settings: Settings, trainer, frames: int = 0) -> ParallelCollection | None:
    """The workers of ``train.collector`` (None for ``single``: the loop collects itself); with
    asynchronous batches the trainer learns by ``train.lag_correction``."""
    if settings.train.collector == "single":
        return None
    config = parallel_config(settings)
    if not config.synchronous and hasattr(trainer, "decoupled"):
        trainer.decoupled = settings.train.lag_correction == "decoupled"
    return ParallelCollection.start(worker_envs(settings, frames), VersionedPolicy(trainer.collect_policy),
                                    trainer.frames_per_batch, config)
