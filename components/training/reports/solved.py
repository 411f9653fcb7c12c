"""What "solved" means, in one place: the training loop, the studies and the tables all ask here.

The paper calls a run solved once its greedy policy cleans the training room. Here: a greedy
check on the training rooms (``components.training.greedy.fast.GreedyCheck``: every room of
the bank, or each of its random starts) cleaned **every** episode (``cleaned_all == 1``),
and, when a step target is set (``train.target_steps``), did so within that many steps on
average. With no target (the default), cleaning every room is enough. A run's
``summary/solved`` and ``summary/frames_to_solve`` are the first check that met this.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence


def is_solved(cleaned_all: float, steps: float | None, target_steps: float | None) -> bool:
    """Whether a greedy check counts as solved.

    Args:
        cleaned_all: the share of the check's episodes that cleaned their room (1.0: all).
        steps: their mean length (``None``: not known, e.g. a check that did not clean all).
        target_steps: the step target (``None``: none; cleaning every room suffices).
    """
    if cleaned_all != 1.0:
        return False
    return target_steps is None or (steps is not None and steps <= target_steps)


def check_solved(result: Mapping[str, float], target_steps: float | None) -> bool:
    """:func:`is_solved` of a greedy check's result (``cleaned_all``, ``steps``)."""
    return is_solved(float(result["cleaned_all"]), result.get("steps"), target_steps)


def first_solve(checks: Sequence[Sequence[float | None]], target_steps: float | None) -> int | None:
    """Frames of the first check ``[frames, mean steps or None, cleaned share]`` that solved; None if none."""
    for frames, steps, cleaned in checks:
        if is_solved(float(cleaned), steps, target_steps):
            return int(frames)
    return None
