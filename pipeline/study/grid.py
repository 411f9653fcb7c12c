"""How many trials a command runs: a searched study's ``n_trials``, or a grid's points not yet held."""

from __future__ import annotations

import itertools
import os
from typing import Any

import optuna

from pipeline.settings.study import StudySettings
from pipeline.study.definition import StudyDefinition

#: Optuna's samplers seed NumPy's RandomState, which takes seeds below 2**32.
SEED_MODULUS = 2**32


def sampler_seed(seed: int, s: StudySettings, study: optuna.Study) -> int:
    """``seed``, moved on by the trials already stored (a continued study draws new points, not its
    first ones again) and, on a shared server, by the process (workers starting together differ)."""
    moved = seed + 7919 * len(study.trials)
    moved = moved if s.storage.startswith("sqlite") else moved + 104729 * os.getpid()
    return moved % SEED_MODULUS


def _key(params: dict[str, Any], names: list[str]) -> tuple:
    return tuple((k, params.get(k)) for k in names)


def queue_grid(study: optuna.Study, grid: dict[str, list[Any]], n: int | None) -> int:
    """Enqueue the grid points no trial holds yet (at most ``n``); the trials now waiting.

    A point counts as held by a complete, pruned, running or waiting trial: a failed point
    is queued again on the next run, a finished one never.
    """
    names = list(grid)
    held = set()
    S = optuna.trial.TrialState
    for t in study.get_trials(deepcopy=False):
        if t.state in (S.COMPLETE, S.PRUNED, S.RUNNING):
            held.add(_key(t.params, names))
        elif t.state == S.WAITING:
            held.add(_key(t.system_attrs.get("fixed_params", {}), names))
    points = [dict(zip(names, values)) for values in itertools.product(*grid.values())]
    left = [p for p in points if _key(p, names) not in held]
    for params in left[:n] if n is not None else left:
        study.enqueue_trial(params)
    return len(study.get_trials(deepcopy=False, states=(S.WAITING,)))


def stop_when_queue_empty(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
    """A grid study ends when no queued point is left (other workers may have taken them)."""
    if not study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.WAITING,)):
        study.stop()


def planned_trials(study: optuna.Study, definition: StudyDefinition, s: StudySettings) -> tuple[int, list]:
    """Trials this command runs (``study.n_trials``; a grid: its points not yet held) and callbacks."""
    grid = definition.grid(s.config)
    if grid is None:
        return int(s.n_trials), []  # a searched study has a number (checked with the settings)
    waiting = queue_grid(study, grid, s.n_trials)
    callbacks: list = [stop_when_queue_empty]
    return waiting, callbacks
