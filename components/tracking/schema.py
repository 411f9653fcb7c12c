"""The metric names every tracked run uses: one schema, so the compare view lines runs up.

Training runs (x-axis "Step" = frames, all envs together, unless said otherwise):

- per iteration: ``train/episode_steps``, ``train/return``, ``train/shaped_return``,
  ``train/episodes`` (running count of finished training episodes), ``greedy/steps``,
  ``greedy/coverage``, ``greedy/cleaned_all`` (greedy check on the training map, every
  ``train.eval_every`` iterations), ``perf/frames_per_s``, ``losses/*``;
- Fig. 9: ``episodes/episode_steps``, whose step is the running episode count;
- once, at the end (step = final frames): ``summary/*`` and ``zeroshot/*`` below;
- in a study, once the trial ends: ``study/*`` (the trial's objective and its parts).

``greedy/steps`` is logged only when the greedy check cleaned the map (a capped episode's
length is the cap, not a result), and ``summary/frames_to_solve`` and
``summary/seconds_to_solve`` only for a solved run (``summary/solved`` says which).

Evaluation runs (``task=evaluate``, and the baselines a training run links to) hold one
planner on one map each: ``eval/<field>`` for the fields of :data:`EVAL_FIELDS`.

No metric key names a map: the map is the tag ``map`` (evaluation) or
``zeroshot_map`` (training), so runs on different rooms still share columns.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

FRAMES = "frames"
EPISODES = "train/episodes"
FIG9_STEPS = "episodes/episode_steps"
#: Per-planner fields of a results document logged as ``eval/<field>`` / ``zeroshot/<field>``.
EVAL_FIELDS = ("coverage", "cleaned_all", "steps", "distance_m", "rotations", "collisions", "revisits",
               "cleaning_time_s", "paper_return")
#: End-of-run summary of a training run.
SOLVED, FRAMES_TO_SOLVE, SECONDS_TO_SOLVE = "summary/solved", "summary/frames_to_solve", "summary/seconds_to_solve"
WALL_S, TOTAL_FRAMES = "summary/wall_s", "summary/frames"
ZEROSHOT_PREFIX, EVAL_PREFIX = "zeroshot/", "eval/"
#: A study trial's numbers, logged on each of its runs: the objective and its parts.
OBJECTIVE, FRAMES_SHARE, SOLVED_SEEDS = "study/objective", "study/frames_share", "study/solved_seeds"
VS_ZIGZAG = "distance_vs_zigzag"
VS_BOUND = "distance_vs_bound"


def train_summary(frames: int, wall_s: float, solved_at_frames: int | None,
                  solved_at_s: float | None) -> dict[str, float]:
    """``summary/*``; an unsolved run has no frames or seconds to solve (``summary/solved`` 0).

    A number in the "frames to solve" column of the compare view is always a run that
    solved: the frames an unsolved run trained are ``summary/frames``.
    """
    out = {SOLVED: float(solved_at_frames is not None), WALL_S: float(wall_s), TOTAL_FRAMES: float(frames)}
    if solved_at_frames is not None:
        out[FRAMES_TO_SOLVE] = float(solved_at_frames)
        out[SECONDS_TO_SOLVE] = float(solved_at_s if solved_at_s is not None else wall_s)
    return out


def greedy_metrics(result: Mapping[str, float]) -> dict[str, float]:
    """A greedy check as ``greedy/*``: its steps only when it cleaned the map (else the cap shows)."""
    return {f"greedy/{k}": float(v) for k, v in result.items() if k != "steps" or result.get("cleaned_all") == 1.0}


def planner_entry(doc: Mapping[str, Any], planner: str) -> Mapping[str, Any] | None:
    """The ``planners`` entry of ``planner`` in a results document."""
    return next((p for p in doc.get("planners", []) if p.get("planner") == planner), None)


def planner_metrics(doc: Mapping[str, Any], planner: str, prefix: str = EVAL_PREFIX,
                    reference: Mapping[str, Any] | None = None) -> dict[str, float]:
    """``<prefix><field>`` of one planner, plus distance relative to the lower bound and to Zigzag.

    Args:
        doc: a results document (``components.evaluation.reports.report``).
        planner: the planner's name in it.
        prefix: ``eval/`` (evaluation runs) or ``zeroshot/`` (a training run's own policy).
        reference: Zigzag's entry on the same map (default: the document's own, if any).
    """
    entry = planner_entry(doc, planner)
    if entry is None:
        raise ValueError(f"expected planner {planner!r} in the results of {doc.get('map')!r}, got "
                         f"{[p.get('planner') for p in doc.get('planners', [])]}")
    out = {f"{prefix}{k}": float(entry[k]) for k in EVAL_FIELDS if entry.get(k) is not None}
    bound = float(doc.get("lower_bound_m", 0.0))
    if bound > 0:
        out[f"{prefix}{VS_BOUND}"] = float(entry["distance_m"]) / bound
    zigzag = reference if reference is not None else planner_entry(doc, "zigzag")
    if zigzag is not None and float(zigzag["distance_m"]) > 0:
        out[f"{prefix}{VS_ZIGZAG}"] = float(entry["distance_m"]) / float(zigzag["distance_m"])
    return {k: v for k, v in out.items() if math.isfinite(v)}


def names(prefix: str, fields: Sequence[str] = EVAL_FIELDS) -> list[str]:
    """``[prefix + field, ...]`` plus the two relative distances."""
    return [f"{prefix}{f}" for f in (*fields, VS_BOUND, VS_ZIGZAG)]
