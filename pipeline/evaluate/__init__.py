"""``task=evaluate``: planners and trained policies on rooms and suites, reported and tracked.

- ``task.py``: the entry (:func:`evaluate_task`): one room, or a suite, and their MLflow runs.
- ``room.py``: :func:`evaluate_map`, one room's ``results.json`` document.
- ``suite.py``: :func:`evaluate_suite`, every room of a suite and the aggregates.
- ``zero_shot.py``: a freshly trained policy beside the baselines (the training task's end).
"""

from pipeline.evaluate.room import evaluate_map
from pipeline.evaluate.suite import evaluate_suite
from pipeline.evaluate.task import evaluate_task

__all__ = ["evaluate_map", "evaluate_suite", "evaluate_task"]
