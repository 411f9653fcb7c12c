"""Planners (or a trained policy) on one room: the ``results.json`` document, pictures, the table.

:func:`evaluate_map` is the evaluation without the command line (the training task's
zero-shot check on ``living20``, the studies, the notebooks call it).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Mapping
from pathlib import Path

from components.env.maps.grid_map import GridMap
from components.evaluation.metrics import CleaningTime
from components.evaluation.reports.report import (format_table, results_document, sensor_info, write_pictures,
                                                  write_results)
from components.evaluation.runner import Policy, evaluate_planner
from pipeline.build import base_env, check_planners_fit
from pipeline.settings.env import EnvSettings

log = logging.getLogger(__name__)


def plan_notes(planners: Mapping[str, Policy]) -> list[str]:
    """One line for each planner that describes its own plan (its first plan's ``note``)."""
    notes = []
    for name, planner in planners.items():
        for plan in getattr(planner, "plans", {}).values():
            note = getattr(plan, "note", None)
            if note:
                notes.append(f"{name}: {note}")
            break
    return notes


def evaluate_map(gmap: GridMap, planners: Mapping[str, Policy], *, env: EnvSettings, episodes: int,
                 max_steps: int, seed: int = 0, out_dir: str | Path | None = None, pictures: bool = True,
                 label: str | None = None, echo: Callable[[str], None] | None = print,
                 time_model: CleaningTime | None = None) -> dict[str, object]:
    """Evaluate ``planners`` on ``gmap``: the ``results.json`` document (also written when asked).

    Args:
        gmap: the room.
        planners: name -> planner or policy (reads the env's tensordict, writes "action").
        env: the env settings (start, diagonal rule, rewards, device).
        episodes: episodes per planner (run as batch rows).
        max_steps: the episode cap (:func:`~pipeline.settings.evaluate.episode_cap`).
        seed: the env's seed (random starts).
        out_dir: where to write ``results.json`` and, with ``pictures``, ``path_<name>.png``.
        label: the map's name in the document (default ``gmap.name``).
        echo: prints the table (``None``: silent).
        time_model: prices ``cleaning_time_s`` (default: ``CleaningTime()``, the config's defaults).
    """
    make_env = lambda n: base_env(env, gmap, n_envs=n, max_steps=max_steps, seed=seed)  # noqa: E731
    check_planners_fit(dict(planners), make_env(1), "eval.planners")
    results = []
    for name, planner in planners.items():
        result = evaluate_planner(planner, make_env, episodes, name=name)
        log.info("%s: %d episodes in %.1f s", name, episodes, result.seconds)
        results.append(result)
    doc = results_document(gmap, results, label, time_model)
    doc["sensor"] = sensor_info(env.sensor_radius, env.sensor_metric)
    if out_dir is not None:
        path = write_results(doc, out_dir)
        log.info("wrote %s", path)
        if pictures:
            write_pictures(gmap, doc, out_dir)
    if echo is not None:
        capped = sum(int(p["capped"]) for p in doc["planners"])  # type: ignore[union-attr]
        cap_line = [f"{capped} episode(s) cut at the cap of {max_steps} steps"] if capped else []
        echo("\n".join([format_table(doc), *plan_notes(planners), *cap_line]))
    return doc
