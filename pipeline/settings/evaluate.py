"""The sections of the tasks that play planners: ``eval`` (``task=evaluate``), ``plan`` and ``watch``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from omegaconf import DictConfig

from components.env.maps.grid_map import GridMap
from components.evaluation.caps import auto_max_steps
from components.evaluation.metrics import DEFAULT_SPEED_MPS, DEFAULT_TURN_S, CleaningTime
from components.training.run_state.checkpoint import load_checkpoint
from pipeline.settings.env import EnvSettings
from pipeline.settings.errors import ConfigError, boolean, names, optional_positive_int, positive_int


@dataclass(frozen=True)
class EvalSettings:
    """The ``eval`` section.

    Attributes:
        planners: what ``task=evaluate`` runs (registry names).
        episodes: episodes per planner (and room).
        checkpoint: a trained policy's checkpoint (``policy`` reads it), or None.
        max_steps: a fixed episode cap, or None (sized by the room, see :func:`episode_cap`).
        max_steps_per_tile: the room-sized cap's steps per reachable tile.
        pictures: write path pictures.
        max_rooms: with a suite, only its first N rooms.
        batched: with a suite, all rooms in one batched env per planner.
        time: the cleaning-time model every report prices paths with.
    """

    planners: tuple[str, ...]
    episodes: int
    checkpoint: str | None
    max_steps: int | None
    max_steps_per_tile: int
    pictures: bool
    max_rooms: int | None
    batched: bool
    time: CleaningTime


@dataclass(frozen=True)
class PlanSettings:
    """``plan.planner``: the registry entry whose path ``task=plan`` writes."""

    planner: str


@dataclass(frozen=True)
class WatchSettings:
    """The ``watch`` section (``task=watch``'s live window)."""

    planner: str
    fps: int
    cell: int | None
    paused: bool
    stop_after: int | None
    screenshot: str | None


def cleaning_time(section: Mapping | None) -> CleaningTime:
    """The time model of ``cleaning_time_s``: ``eval.speed_mps`` and ``eval.turn_s``."""
    section = section or {}
    speed, turn = section.get("speed_mps", DEFAULT_SPEED_MPS), section.get("turn_s", DEFAULT_TURN_S)
    try:
        return CleaningTime(speed_mps=speed, turn_s=turn)
    except ValueError as err:
        raise ConfigError(f"eval.{err}") from err


def load_eval(e: DictConfig, registry: list[str]) -> EvalSettings:
    """The checked ``eval`` section."""
    planners = names(e.planners, "eval.planners", f"planner names from {registry}", allowed=registry, noun="planner")
    return EvalSettings(
        planners=planners, episodes=positive_int(e.episodes, "eval.episodes"),
        checkpoint=None if e.get("checkpoint") is None else str(e.checkpoint),
        max_steps=optional_positive_int(e.get("max_steps"), "eval.max_steps"),
        max_steps_per_tile=positive_int(e.max_steps_per_tile, "eval.max_steps_per_tile"),
        pictures=boolean(e.get("pictures", True), "eval.pictures"),
        max_rooms=optional_positive_int(e.get("max_rooms"), "eval.max_rooms"),
        batched=boolean(e.get("batched", False), "eval.batched"), time=cleaning_time(e))


def _registry_name(value: object, key: str, registry: list[str]) -> str:
    if not isinstance(value, str) or value not in registry:
        raise ConfigError(f"{key}: expected one of {registry}, got {value!r}")
    return value


def load_plan(p: DictConfig | None, registry: list[str]) -> PlanSettings:
    return PlanSettings(planner=_registry_name((p or {}).get("planner"), "plan.planner", registry))


def load_watch(w: DictConfig, registry: list[str]) -> WatchSettings:
    return WatchSettings(planner=_registry_name(w.planner, "watch.planner", registry),
                         fps=positive_int(w.fps, "watch.fps"), cell=optional_positive_int(w.cell, "watch.cell"),
                         paused=boolean(w.paused, "watch.paused"),
                         stop_after=optional_positive_int(w.stop_after, "watch.stop_after"),
                         screenshot=None if w.screenshot is None else str(w.screenshot))


def episode_cap(ev: EvalSettings, env: EnvSettings, gmap: GridMap, *, env_override: bool = True) -> int:
    """The evaluation's episode cap on ``gmap``.

    ``eval.max_steps`` when set; else ``env.max_steps`` when it was given on the command
    line (and ``env_override``; the training task's zero-shot evaluation passes False, as
    its ``env.max_steps`` is the training cap); else
    ``max(env.max_steps, eval.max_steps_per_tile * reachable tiles)``, so large rooms are
    not cut short.
    """
    if ev.max_steps is not None:
        return ev.max_steps
    if env_override and env.max_steps_given:
        return env.max_steps
    return auto_max_steps(gmap, env.max_steps, ev.max_steps_per_tile)


def check_checkpoint_variant(checkpoint: str | None, variant: str, variant_given: bool) -> str | None:
    """The variant a policy checkpoint was trained with (its observations), or None without one.

    A different ``variant=`` given on the command line is refused, not ignored.

    Raises:
        ConfigError: ``variant=`` given and not the checkpoint's, or an unreadable checkpoint.
    """
    if checkpoint is None:
        return None
    try:
        trained = load_checkpoint(str(checkpoint)).get("variant")
    except (FileNotFoundError, ValueError) as err:
        raise ConfigError(f"eval.checkpoint: {err}") from err
    name = trained.get("name") if isinstance(trained, Mapping) else None
    if name is not None and name != variant and variant_given:
        raise ConfigError(f"variant={variant}: the policy in eval.checkpoint was trained with "
                          f"variant={name} and reads that variant's observations; expected variant={name} "
                          "or no variant= at all")
    return name
