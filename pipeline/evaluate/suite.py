"""``task=evaluate env.map=suite:<name>``: every planner on every room of a suite, and aggregates.

``python -m pipeline.run task=evaluate env.map=suite:test eval.planners=[zigzag,greedy,tour]``
runs each planner on each room (one log line a room, each room with its own auto cap
:func:`~pipeline.settings.evaluate.episode_cap`), writes ``results.json`` (one row per room and
planner, plus per-planner aggregates; see :mod:`components.evaluation.reports.suite_report`) and
``rooms.csv`` to the run folder after every room, prints the aggregate table, draws
``suite.png`` and logs one MLflow run with the metrics ``suite/<planner>/<aggregate field>``
and a child run per planner (:mod:`components.tracking.suite_run`). ``eval.max_rooms=N``
evaluates the suite's first N rooms only.

The ``*_vs_zigzag`` ratios need ``zigzag`` among the planners; without it they are
``null`` and a note says so (Zigzag is not run behind the user's back).

:func:`evaluate_suite` is the same evaluation without Hydra, e.g. for benchmarks::

    from pipeline.evaluate import evaluate_suite
    doc = evaluate_suite("test", {"zigzag": ZigzagPlanner(), "mine": my_policy_planner})
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path

from omegaconf import OmegaConf

from components.env.maps.grid_map import GridMap
from components.env.maps.suites import get_suite, suite_rooms
from components.evaluation.reports.aggregate import CLASSICAL, REFERENCE, TOUR_REFERENCE, aggregate
from components.evaluation.batched_rooms import run_rooms
from components.evaluation.caps import auto_max_steps
from components.evaluation.metrics import CleaningTime, summarize
from components.evaluation.reports.report import map_info, sensor_info, time_info, with_tour_ratio
from components.evaluation.runner import Policy
from components.evaluation.reports.suite_report import slim_room, write_suite_results
from pipeline.build import base_env, check_planners_fit
from pipeline.evaluate.room import evaluate_map
from pipeline.settings.env import EnvSettings, load_env

log = logging.getLogger(__name__)
_CONFIG = Path(__file__).resolve().parents[1] / "conf" / "config.yaml"
#: Loggers with a line per planner and room (timings, tour solves).
_CHATTY = ("pipeline.evaluate.room", "components.planners.tours.tsp")


def default_env() -> EnvSettings:
    """The env settings of ``task=evaluate``'s default config (``pipeline/conf/config.yaml`` with
    ``task/evaluate.yaml``'s start: each room's own), without Hydra."""
    task = OmegaConf.load(_CONFIG.parent / "task" / "evaluate.yaml")
    section = OmegaConf.merge(OmegaConf.load(_CONFIG).env, task.env)
    return load_env(section, "cpu")  # type: ignore[arg-type]


@contextmanager
def _quiet(names: tuple[str, ...]) -> Iterator[None]:
    """Raise the loggers ``names`` to WARNING for a while: a suite logs one line a room, not a planner."""
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(max(logging.WARNING, lg.getEffectiveLevel()))
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)


def _notes(names: list[str], sensor: dict[str, object]) -> list[str]:
    notes = []
    if sensor["radius"] is not None and TOUR_REFERENCE not in names:
        notes.append(f"a range sensor is on but {TOUR_REFERENCE} is not among the planners: the price of not knowing "
                     f"(cleaning_time_vs_lane_tour, against the full-map {TOUR_REFERENCE}) is absent; add it to "
                     "eval.planners for it")
    if REFERENCE not in names:
        notes.append(f"{REFERENCE} is not among the planners: the *_vs_zigzag ratios are absent (null); "
                     f"add it to eval.planners for them")
    if not any(n in CLASSICAL for n in names):
        notes.append(f"no classical planner ({', '.join(CLASSICAL)}) ran: distance_vs_best_classical is absent")
    return notes


def _document(suite: str, names: list[str], episodes: int, rooms: list[dict[str, object]],
              complete: bool, time_model: CleaningTime | None = None,
              env: EnvSettings | None = None) -> dict[str, object]:
    sensor = sensor_info(None) if env is None else sensor_info(env.sensor_radius, env.sensor_metric)
    return {"suite": suite, "episodes": episodes, "planners": names, "complete": complete, **time_info(time_model),
            "aggregates": aggregate(rooms) if rooms else [], "rooms": rooms, "notes": _notes(names, sensor),
            "sensor": sensor}


def _room_line(i: int, n: int, room: Mapping[str, object], seconds: float) -> str:
    parts = [f"{p['planner']} {p['distance_m']:.1f} m" + ("" if p["cleaned_all"] == 1 else
                                                         f" (coverage {100 * p['coverage']:.1f}%)")
             for p in room["planners"]]  # type: ignore[union-attr]
    return f"room {i}/{n} {room['map']} (cap {room['max_steps']}): {', '.join(parts)} [{seconds:.1f} s]"


def _cap_rule(max_steps: int | Callable[[GridMap], int] | None, env_cap: int) -> Callable[[GridMap], int]:
    if callable(max_steps):
        return max_steps
    if max_steps is None:
        return lambda gmap: auto_max_steps(gmap, env_cap)
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
        raise ValueError(f"max_steps: expected a positive integer, a function of the room or None, got {max_steps!r}")
    return lambda gmap: max_steps


def _suite_maps(suite: str, max_rooms: int | None, block_corner_cutting: bool) -> list[GridMap]:
    rooms = suite_rooms(suite)
    if max_rooms is not None:
        rooms = rooms[:max_rooms]
    return [g if g.block_corner_cutting == block_corner_cutting else
            GridMap(g.obstacles, g.start, g.heading, g.name, block_corner_cutting) for g in rooms]


def _batched_rows(rooms: list[GridMap], caps: list[int], planners: Mapping[str, Policy], env: EnvSettings,
                  episodes: int, seed: int, progress: Callable[[str], None] | None,
                  time_model: CleaningTime | None = None) -> list[dict[str, object]]:
    """Every room at once, one batched env per planner (:mod:`components.evaluation.batched_rooms`)."""
    results, sensor = {}, sensor_info(None)
    for name, planner in planners.items():
        t0 = time.perf_counter()
        batch = base_env(env, rooms, n_envs=len(rooms) * episodes, max_steps=max(caps), seed=seed,
                         map_sampling="cycle")
        sensor = sensor_info(batch.sensor_radius, batch.sensor_metric)  # as each room's own run says it
        check_planners_fit({name: planner}, batch, "eval.planners")
        results[name] = run_rooms(planner, batch, caps)
        if progress is not None:
            progress(f"{name}: {len(rooms)} rooms x {episodes} episode(s) in one batch [{time.perf_counter() - t0:.1f} s]")
    return [{**slim_room({**map_info(g), **time_info(time_model), "planners": with_tour_ratio(
                          [summarize(n, results[n][r], (), time_model) for n in planners])}, caps[r]),
             "sensor": sensor}
            for r, g in enumerate(rooms)]


def evaluate_suite(suite: str, planners: Mapping[str, Policy], *, env: EnvSettings | None = None,
                   episodes: int = 1, max_steps: int | Callable[[GridMap], int] | None = None,
                   max_rooms: int | None = None, seed: int = 0,
                   out_dir: str | Path | None = None, batched: bool = False,
                   progress: Callable[[str], None] | None = log.info,
                   time_model: CleaningTime | None = None) -> dict[str, object]:
    """Evaluate ``planners`` on every room of ``suite``: the suite's ``results.json`` document.

    Args:
        suite: a suite name (``test``, ``smoke``, ``builtin``; ``suite:`` prefix optional).
        planners: name -> planner or policy (as :func:`~pipeline.evaluate.room.evaluate_map` takes).
        env: the env settings (rules, rewards, device; its ``block_corner_cutting`` applies to
            every room); default: :func:`default_env`.
        episodes: episodes per room and planner.
        max_steps: the episode cap: a number, a function of the room, or ``None`` for
            :func:`~components.evaluation.caps.auto_max_steps` with ``env.max_steps``.
        max_rooms: evaluate only the suite's first ``max_rooms`` rooms.
        seed: the env's seed (random starts, sampling planners).
        out_dir: write ``results.json`` and ``rooms.csv`` there (after every room, unless batched).
        batched: play all rooms at once, one batched env per planner (each room still has
            its own cap; the same numbers for deterministic planners, and much faster for a
            learned policy); else room after room.
        progress: gets one line per room, or per planner when batched (``None``: silent).
        time_model: prices each planner's ``cleaning_time_s`` (default: ``CleaningTime()``).

    Raises:
        MapError: an unknown suite. ValueError: bad ``episodes`` or ``max_rooms``.
    """
    env = default_env() if env is None else env
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes: expected a positive integer, got {episodes!r}")
    if max_rooms is not None and (isinstance(max_rooms, bool) or not isinstance(max_rooms, int) or max_rooms < 1):
        raise ValueError(f"max_rooms: expected a positive integer or None, got {max_rooms!r}")
    rooms = _suite_maps(suite, max_rooms, env.block_corner_cutting)
    rule = _cap_rule(max_steps, env.max_steps)
    caps, names, name = [rule(g) for g in rooms], list(planners), get_suite(suite).name
    if batched:
        rows = _batched_rows(rooms, caps, planners, env, episodes, seed, progress, time_model)
        doc = _document(name, names, episodes, rows, complete=True, time_model=time_model, env=env)
        if out_dir is not None:
            write_suite_results(doc, out_dir)
        return doc
    rows: list[dict[str, object]] = []
    doc = _document(name, names, episodes, rows, complete=False, time_model=time_model, env=env)
    for i, (gmap, cap) in enumerate(zip(rooms, caps), 1):
        t0 = time.perf_counter()
        with _quiet(_CHATTY):
            room = evaluate_map(gmap, planners, env=env, episodes=episodes, max_steps=cap,
                                seed=seed, pictures=False, echo=None, time_model=time_model)
        rows.append(slim_room(room, cap))
        if progress is not None:
            progress(_room_line(i, len(rooms), rows[-1], time.perf_counter() - t0))
        doc = _document(name, names, episodes, rows, complete=i == len(rooms), time_model=time_model, env=env)
        if out_dir is not None:
            write_suite_results(doc, out_dir)
    return doc


__all__ = ["default_env", "evaluate_suite"]
