"""``task=evaluate``: run planners (or a trained policy) on one room or a suite; ``results.json`` and MLflow.

``python -m pipeline.run task=evaluate env.map=living20 eval.planners=[random,zigzag,greedy,tour]
eval.episodes=K seed=S`` (``eval.planners=[policy] eval.checkpoint=FILE`` for a trained
policy; ``hydra.run.dir=DIR`` picks the output folder) writes ``DIR/results.json``,
``DIR/path_<planner>.png`` and prints a table; ``env.map=suite:<name>`` plays every room of
the suite (:mod:`pipeline.evaluate.suite`). Planner names resolve through the registry
``planners`` (``pipeline/conf/planners/registry.yaml``).
"""

from __future__ import annotations

import logging
import time
from pathlib import Path

from components.env.maps.grid_map import GridMap
from components.env.maps.suites import get_suite, is_suite
from components.evaluation.reports.report import PAPER_MAP
from components.evaluation.reports.suite_figure import SUITE_PNG, render_suite_png
from components.evaluation.reports.suite_report import ROOMS_CSV, format_suite_table, suite_markdown
from components.evaluation.reports.report import RESULTS_FILE
from components.evaluation.reports.table_i import write_table_i
from components.tracking.suite_run import log_suite
from pipeline.evaluate.room import evaluate_map
from pipeline.evaluate.suite import evaluate_suite
from pipeline.runs.outputs import output_dir
from pipeline.runs.tracking import log_room
from pipeline.settings.errors import ConfigError
from pipeline.settings.evaluate import episode_cap
from pipeline.settings.load import Settings
from pipeline.settings.params import evaluate_params

log = logging.getLogger(__name__)


def evaluate_task(settings: Settings) -> dict[str, object]:
    """The ``task=evaluate`` entry point (``pipeline/conf/task/evaluate.yaml``)."""
    if is_suite(settings.env.map):
        return evaluate_suite_task(settings)
    ev = settings.eval
    gmap = settings.room or settings.env.room()
    max_steps = episode_cap(ev, settings.env, gmap)
    planners = settings.planners.build(ev.planners)
    log.info("evaluate %s on %s: %d episodes, cap %d steps", list(ev.planners), settings.env.map, ev.episodes,
             max_steps)
    out = output_dir()
    started = now_ms()
    doc = evaluate_map(gmap, planners, env=settings.env, episodes=ev.episodes, max_steps=max_steps,
                       seed=settings.seed, out_dir=out, pictures=ev.pictures, label=settings.env.map,
                       time_model=ev.time)
    track_evaluation(settings, gmap, doc, max_steps, out, started)
    return doc


def now_ms() -> int:
    """The time now, as MLflow's runs count it (ms since the epoch): a run logged after its work starts here."""
    return int(time.time() * 1000)


def track_evaluation(settings: Settings, gmap: GridMap, doc: dict[str, object], max_steps: int, out: Path,
                     started: int | None = None) -> None:
    """Log a ``task=evaluate`` result as a room run with a child per planner (``tracking.eval_experiment``):
    its description the table (Table I's columns), its duration the evaluation's (from ``started``)."""
    files = [out / "results.json"]
    if doc["map"] == PAPER_MAP:
        files += write_table_i(doc, out / "table_i")
    runs = log_room(settings, gmap, doc, planners=settings.eval.planners, episodes=settings.eval.episodes,
                    max_steps=max_steps, params=evaluate_params(settings, max_steps), folder=out, files=files,
                    reuse=False, start_time=started)
    print(f"logged to {settings.tracking.eval_experiment}: room run {runs.run_id}, "
          + ", ".join(f"{p} {r}" for p, r in runs.planners.items()))


def evaluate_suite_task(settings: Settings) -> dict[str, object]:
    """``task=evaluate`` when ``env.map`` is ``suite:<name>``."""
    ev, t = settings.eval, settings.tracking
    suite = get_suite(settings.env.map).name
    planners = settings.planners.build(ev.planners)
    out = output_dir()
    rooms = len(get_suite(suite)) if ev.max_rooms is None else min(ev.max_rooms, len(get_suite(suite)))
    log.info("evaluate %s on suite:%s (%d rooms), %s episode(s) a room", list(ev.planners), suite, rooms, ev.episodes)
    started = now_ms()
    doc = evaluate_suite(suite, planners, env=settings.env, episodes=ev.episodes,
                         max_steps=lambda g: episode_cap(ev, settings.env, g), max_rooms=ev.max_rooms,
                         seed=settings.seed, out_dir=out, batched=ev.batched, time_model=ev.time)
    print(format_suite_table(doc))
    files = [out / RESULTS_FILE, out / ROOMS_CSV]
    if ev.pictures:
        files.append(render_suite_png(doc, out / SUITE_PNG))
    log.info("wrote %s", ", ".join(str(f) for f in files))
    try:
        run_id = log_suite(doc, uri=t.uri, experiment=t.eval_experiment,
                           run_name=f"evaluate-suite-{suite}-s{settings.seed}{t.run_suffix}",
                           params={"seed": settings.seed, "max_rooms": ev.max_rooms}, files=files,
                           artifacts=t.artifacts, start_time=started, description=suite_markdown(doc))
    except ValueError as err:
        raise ConfigError(f"tracking.uri: {err}") from err
    log.info("logged the aggregates to MLflow experiment %s, run %s (a child run per planner)", t.eval_experiment,
             run_id)
    return doc
