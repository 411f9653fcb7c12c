"""``task=evaluate``: run planners (or a trained policy) on one map and write ``results.json``.

``python -m pipeline.run task=evaluate env.map=living20 eval.planners=[random,zigzag,greedy,tour]
eval.episodes=K seed=S`` (``eval.planners=[policy] eval.checkpoint=FILE`` for a trained
policy; ``hydra.run.dir=DIR`` picks the output folder) writes ``DIR/results.json``,
``DIR/path_<planner>.png`` and prints a table. Planner names resolve through the config
registry ``planners`` (``pipeline/conf/planners/registry.yaml``: one ``_target_`` factory
a name, called with a :class:`~components.planners.base.PlannerContext`).

:func:`evaluate_map` is the same evaluation without Hydra (e.g. for the training task's
zero-shot check on ``living20``).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig, ListConfig

from components.env.maps.grid_map import GridMap
from components.env.maps.loader import load_map
from components.env.maps.suites import is_suite
from components.evaluation.caps import auto_max_steps
from components.evaluation.metrics import DEFAULT_SPEED_MPS, DEFAULT_TURN_S, CleaningTime
from components.evaluation.report import PAPER_MAP, format_table, results_document, write_pictures, write_results
from components.evaluation.table_i import write_table_i
from components.evaluation.runner import Policy, evaluate_planner
from components.planners.base import PlannerContext
from pipeline.envs import apply_start, make_base_env
from pipeline.errors import ConfigError, positive_int
from pipeline.outputs import output_dir
from pipeline.params import evaluate_params
from pipeline.store_checks import check_store
from pipeline.tracking import log_room

log = logging.getLogger(__name__)


def planner_names(cfg: DictConfig) -> list[str]:
    """The names in ``eval.planners``, checked against the ``planners`` registry.

    Raises:
        ConfigError: not a list of names, empty, repeated or unknown names.
    """
    raw = cfg.eval.planners
    names = [raw] if isinstance(raw, str) else list(raw) if isinstance(raw, (ListConfig, list, tuple)) else None
    allowed = sorted(cfg.get("planners") or {})
    if not names or not all(isinstance(n, str) for n in names):
        raise ConfigError(f"eval.planners: expected a list of planner names from {allowed}, got {raw!r}")
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise ConfigError(f"eval.planners: unknown planner {unknown[0]!r}; expected names from {allowed}")
    if len(set(names)) != len(names):
        raise ConfigError(f"eval.planners: expected each planner once, got {names}")
    return names


def cleaning_time(cfg: DictConfig) -> CleaningTime:
    """The time model of ``cleaning_time_s``: ``eval.speed_mps`` and ``eval.turn_s``.

    Raises:
        ConfigError: a speed that is not a number > 0, or a turn time that is not a number >= 0.
    """
    section = cfg.get("eval") or {}
    speed, turn = section.get("speed_mps", DEFAULT_SPEED_MPS), section.get("turn_s", DEFAULT_TURN_S)
    try:
        return CleaningTime(speed_mps=speed, turn_s=turn)
    except ValueError as err:
        raise ConfigError(f"eval.{err}") from err


def planner_context(cfg: DictConfig) -> PlannerContext:
    """The :class:`PlannerContext` of a run's config."""
    checkpoint = cfg.eval.get("checkpoint")
    return PlannerContext(block_corner_cutting=bool(cfg.env.block_corner_cutting), seed=int(cfg.seed),
                          checkpoint=None if checkpoint is None else str(checkpoint), device=str(cfg.device))


def build_planners(cfg: DictConfig, names: Sequence[str] | None = None,
                   checkpoint: str | Path | None = None) -> dict[str, Policy]:
    """Planners by name from the registry (default names: ``eval.planners``).

    ``checkpoint`` stands in for ``eval.checkpoint`` (the training task's fresh policy).

    Raises:
        ConfigError: an unknown name, or a planner that refuses its settings.
    """
    names = planner_names(cfg) if names is None else list(names)
    ctx = planner_context(cfg)
    if checkpoint is not None:
        ctx = dataclasses.replace(ctx, checkpoint=str(checkpoint))
    planners: dict[str, Policy] = {}
    for name in names:
        entry = cfg.planners.get(name) if cfg.get("planners") else None
        if entry is None:
            raise ConfigError(f"eval.planners: unknown planner {name!r}; expected names from "
                              f"{sorted(cfg.get('planners') or {})}")
        try:
            planners[name] = instantiate(entry, _partial_=True)(ctx)
        except (ValueError, TypeError) as err:
            raise ConfigError(f"planner {name!r}: {err}") from err
    return planners


def _overridden(key: str) -> bool:
    """Whether ``key`` was given on the command line of this Hydra run."""
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return False
    overrides = HydraConfig.get().overrides.task
    return any(o.split("=", 1)[0].lstrip("+~") == key for o in overrides)


def _env_max_steps_overridden() -> bool:
    """Whether ``env.max_steps`` was given on the command line of this Hydra run."""
    return _overridden("env.max_steps")


def check_checkpoint_variant(cfg: DictConfig) -> None:
    """A policy is evaluated with the observations of the variant it was trained with (its
    checkpoint's); a different ``variant=`` given on the command line is refused, not ignored.

    Raises:
        ConfigError: ``variant=`` given and not the checkpoint's, or an unreadable checkpoint.
    """
    from components.training.checkpoint import load_checkpoint

    checkpoint = cfg.eval.get("checkpoint")
    if checkpoint is None:
        return
    try:
        trained = load_checkpoint(str(checkpoint)).get("variant")
    except (FileNotFoundError, ValueError) as err:
        raise ConfigError(f"eval.checkpoint: {err}") from err
    name = trained.get("name") if isinstance(trained, Mapping) else None
    if name is not None and name != cfg.variant.name:
        if _overridden("variant"):
            raise ConfigError(f"variant={cfg.variant.name}: the policy in eval.checkpoint was trained with "
                              f"variant={name} and reads that variant's observations; expected variant={name} "
                              "or no variant= at all")
        log.info("policy: using the checkpoint's variant=%s (its observations)", name)


def eval_max_steps(cfg: DictConfig, gmap: GridMap, *, env_override: bool = True) -> int:
    """The evaluation's episode cap.

    ``eval.max_steps`` when set; else ``env.max_steps`` when it was given on the command
    line (and ``env_override``; the training task's zero-shot evaluation passes False, as
    its ``env.max_steps`` is the training cap); else
    ``max(env.max_steps, eval.max_steps_per_tile * reachable tiles)``, so large rooms are
    not cut short.
    """
    explicit = cfg.eval.get("max_steps")
    if explicit is not None:
        return positive_int(explicit, "eval.max_steps")
    env_cap = positive_int(cfg.env.max_steps, "env.max_steps")
    if env_override and _env_max_steps_overridden():
        return env_cap
    per_tile = positive_int(cfg.eval.max_steps_per_tile, "eval.max_steps_per_tile")
    return auto_max_steps(gmap, env_cap, per_tile)


def _tour_notes(planners: Mapping[str, Policy], gmap: GridMap) -> list[str]:
    notes = []
    for name, planner in planners.items():
        for plan in getattr(planner, "plans", {}).values():
            if hasattr(plan, "note"):  # a planner that describes its own plan
                notes.append(f"{name}: {plan.note}")
                break
            how = "from the cache" if plan.cached else f"solved in {plan.solve_s:.2f} s"
            notes.append(f"{name}: LKH tour {how}: {plan.tour_distance_m:.1f} m, "
                         f"{100 * (plan.tour_distance_m - plan.lower_bound_m) / max(plan.lower_bound_m, 1e-9):+.1f}% "
                         f"over the lower bound {plan.lower_bound_m:.1f} m; greedy {plan.greedy_distance_m:.1f} m; "
                         f"followed: {plan.source}")
            break
    return notes


def evaluate_map(gmap: GridMap, planners: Mapping[str, Policy], *, env_cfg: DictConfig, episodes: int,
                 max_steps: int, seed: int = 0, out_dir: str | Path | None = None, pictures: bool = True,
                 label: str | None = None, device: str = "cpu",
                 echo: Callable[[str], None] | None = print,
                 time_model: CleaningTime | None = None) -> dict[str, object]:
    """Evaluate ``planners`` on ``gmap``: the ``results.json`` document (also written when asked).

    Args:
        gmap: the room.
        planners: name -> planner or policy (reads the env's tensordict, writes "action").
        env_cfg: the ``env`` config section (start, diagonal rule, rewards).
        episodes: episodes per planner (run as batch rows).
        max_steps: the episode cap (see :func:`eval_max_steps`).
        seed: the env's seed (random starts).
        out_dir: where to write ``results.json`` and, with ``pictures``, ``path_<name>.png``.
        label: the map's name in the document (default ``gmap.name``).
        device: torch device of the env.
        echo: prints the table (``None``: silent).
        time_model: prices ``cleaning_time_s`` (default: ``CleaningTime()``, the config's defaults;
            :func:`cleaning_time` reads ``eval.speed_mps`` and ``eval.turn_s``).
    """
    episodes = positive_int(episodes, "eval.episodes")
    make_env = lambda n: make_base_env(env_cfg, gmap, n_envs=n, max_steps=max_steps, seed=seed,  # noqa: E731
                                       device=device)
    results = []
    for name, planner in planners.items():
        result = evaluate_planner(planner, make_env, episodes, name=name)
        log.info("%s: %d episodes in %.1f s", name, episodes, result.seconds)
        results.append(result)
    doc = results_document(gmap, results, label, time_model)
    if out_dir is not None:
        path = write_results(doc, out_dir)
        log.info("wrote %s", path)
        if pictures:
            write_pictures(gmap, doc, out_dir)
    if echo is not None:
        echo("\n".join([format_table(doc), *_tour_notes(planners, gmap),
                        f"episodes capped at {max_steps} steps"]))
    return doc


def eval_map(cfg: DictConfig) -> GridMap:
    """The one room ``env.map`` names (a built-in room or a map file), under the env's diagonal rule,
    with the start ``env.start=[row,col]`` names (if it names a tile).

    Raises:
        ConfigError: ``env.map`` is not a non-empty string, or a bad ``env.start`` tile.
        MapError, FileNotFoundError: a bad or missing map file.
    """
    spec = cfg.env.map
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"env.map: expected a built-in room name, a map file or suite:<name>, got {spec!r}")
    gmap = load_map(spec)
    return apply_start(cfg.env, gmap.with_rule(bool(cfg.env.block_corner_cutting)))


def evaluate_task(cfg: DictConfig) -> dict[str, object]:
    """The ``task=evaluate`` entry point (``pipeline/conf/task/evaluate.yaml``)."""
    names = planner_names(cfg)
    time_model = cleaning_time(cfg)
    spec = cfg.env.map
    if is_suite(spec):
        from pipeline.evaluate_suite import evaluate_suite_task

        return evaluate_suite_task(cfg)  # checks the store once the suite's own settings are known good
    gmap = eval_map(cfg)
    episodes = positive_int(cfg.eval.episodes, "eval.episodes")
    max_steps = eval_max_steps(cfg, gmap)
    if "policy" in names:
        check_checkpoint_variant(cfg)
    planners = build_planners(cfg, names)
    check_store(cfg)  # before the evaluation: a store that cannot take its result is said at once
    log.info("evaluate %s on %s: %d episodes, cap %d steps", names, spec, episodes, max_steps)
    out = output_dir()
    pictures = bool(cfg.eval.get("pictures", True))
    doc = evaluate_map(gmap, planners, env_cfg=cfg.env, episodes=episodes, max_steps=max_steps,
                       seed=int(cfg.seed), out_dir=out, pictures=pictures, label=spec, device=str(cfg.device),
                       time_model=time_model)
    track_evaluation(cfg, gmap, doc, names, episodes, max_steps, out)
    return doc


def track_evaluation(cfg: DictConfig, gmap: GridMap, doc: dict[str, object], names: Sequence[str], episodes: int,
                     max_steps: int, out: Path) -> None:
    """Log a ``task=evaluate`` result as a room run with a child per planner (``tracking.eval_experiment``)."""
    files = [out / "results.json"]
    if doc["map"] == PAPER_MAP:
        files += write_table_i(doc, out / "table_i")
    runs = log_room(cfg, gmap, doc, planners=names, episodes=episodes, max_steps=max_steps,
                    params=evaluate_params(cfg, max_steps), folder=out, files=files, reuse=False)
    print(f"logged to {cfg.tracking.eval_experiment}: room run {runs.run_id}, "
          + ", ".join(f"{p} {r}" for p, r in runs.planners.items()))


__all__ = ["build_planners", "cleaning_time", "eval_map", "eval_max_steps", "evaluate_map", "evaluate_task", "planner_names"]
