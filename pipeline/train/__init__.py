"""``task=train``: :func:`train_task` (the command line's entry) and :func:`train` (one tracked training).

- ``task.py``: the entry: train, evaluate zero-shot, write ``results.json``, register the policy.
- ``session.py``: one training session: envs, trainer, resume or warm start, the tracked loop.
- ``warm_start.py``: behaviour cloning (and DAgger) on a planner's paths before RL.
- ``metrics_queue.py``: metrics reach the store only together with the checkpoint holding them.
- ``model.py``: the policy in MLflow's model registry.
"""

from pipeline.train.session import train
from pipeline.train.task import describe_run, train_task

__all__ = ["describe_run", "train", "train_task"]
