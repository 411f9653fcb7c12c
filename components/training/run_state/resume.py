"""A resume continues the run that was started, or says what changed.

A run killed on ``A/room.txt`` with R = 1.5 and resumed with ``env.map=B/room.txt
shaping.base=3.0`` used to train on B with R = 3.0 while MLflow still said A and 1.5. The
checkpoint holds the resolved config and a fingerprint of the training maps' content; a
resume compares every setting that changes what is learned, and the maps themselves (a
different room under the same file name counts), and refuses any difference unless
``train.resume_override=true``.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from typing import Any

from components.env.maps.grid_map import GridMap

#: Sections whose every value changes what a run learns.
LEARNING_SECTIONS = ("seed", "env", "variant", "algo", "shaping", "dnut")
#: ``train`` keys that do not: how the run is operated, its final evaluation, and what only a
#: fresh run reads (its starting weights: a resume takes them from the checkpoint).
TRAIN_OPERATIONAL = {"resume", "resume_override", "progress", "checkpoint_dir", "checkpoint_every", "max_seconds",
                     "eval_maps", "eval_planners", "eval_episodes", "eval_policies", "eval_start", "init_from",
                     "warm_start", "collect_threads", "update_threads"}
OVERRIDE_KEY = "train.resume_override"


class ResumeRefused(ValueError):
    """A resume that would change what the run learns (its settings or its maps)."""


def maps_fingerprint(maps: Sequence[GridMap]) -> str:
    """A hash of the training rooms' content: obstacles, start, heading, diagonal rule."""
    h = hashlib.sha256()
    for gmap in maps:
        h.update(gmap.obstacles.tobytes())
        h.update(repr((gmap.obstacles.shape, tuple(gmap.start), gmap.heading, gmap.block_corner_cutting)).encode())
    return h.hexdigest()[:16]


def flat_settings(node: Any, prefix: str) -> dict[str, Any]:
    """``node`` flattened to ``{"a.b.0.c": value}`` (lists by index, so each transform argument stands alone)."""
    if isinstance(node, Mapping):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flat_settings(value, f"{prefix}.{key}" if prefix else str(key)))
        return out
    if isinstance(node, (list, tuple)):  # a variant's transform list: each argument on its own
        out = {}
        for i, value in enumerate(node):
            out.update(flat_settings(value, f"{prefix}.{i}"))
        return out
    return {prefix: node}


def learning_settings(config: Mapping[str, Any]) -> dict[str, Any]:
    """The flattened settings of a resolved config that change what is learned."""
    out: dict[str, Any] = {}
    for section in LEARNING_SECTIONS:
        if section in config:
            out.update(flat_settings(config[section], section))
    if str(config.get("env", {}).get("map")) != "generated":  # the generator is not used then
        out = {k: v for k, v in out.items() if not k.startswith(("env.generator.", "env.generator_bank"))}
    out.update({k: v for k, v in flat_settings(config.get("train", {}), "train").items()
                if k.split(".")[1] not in TRAIN_OPERATIONAL})
    return out


def flat_changes(before: Mapping[str, Any], after: Mapping[str, Any]) -> list[str]:
    """``key: before -> after`` for each flattened setting that differs.

    A key only one side has counts, unless the other side's value is null: a key added to
    the config since (``train.stop_when_solved``), at its null default, changes nothing.
    """
    missing = object()
    changes = []
    for key in sorted(set(before) | set(after)):
        old, new = before.get(key, missing), after.get(key, missing)
        if old == new or (old is missing and new is None) or (old is None and new is missing):
            continue
        show = lambda v: "(unset)" if v is missing else repr(v)[-80:]  # noqa: E731 - a path's end names it
        changes.append(f"{key}: {show(old)} -> {show(new)}")
    return changes


def config_changes(saved: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    """``key: saved -> now`` for each learning setting that differs (:func:`flat_changes`)."""
    return flat_changes(learning_settings(saved), learning_settings(now))


def resume_changes(state: Mapping[str, Any], config: Mapping[str, Any], maps: Sequence[GridMap]) -> list[str]:
    """What differs between the checkpoint ``state`` and this resume (its config and training maps)."""
    changes = config_changes(state.get("config") or {}, config) if "config" in state else []
    saved = state.get("maps_fingerprint")
    if saved is not None and saved != maps_fingerprint(maps):
        changes.append(f"the content of env.map={config.get('env', {}).get('map')!r} (a different room)")
    return changes


def check_resume(state: Mapping[str, Any], config: Mapping[str, Any], maps: Sequence[GridMap],
                 override: bool) -> list[str]:
    """The changes a resume makes (empty: none); refused unless ``override``.

    Raises:
        ResumeRefused: the resume changes settings that change the learning, or the map.
    """
    changes = resume_changes(state, config, maps)
    if changes and not override:
        shown = "; ".join(changes[:5]) + (f"; and {len(changes) - 5} more" if len(changes) > 5 else "")
        raise ResumeRefused(f"the checkpoint was trained with other settings (expected the run's own, "
                            f"or {OVERRIDE_KEY}=true to resume with these anyway): {shown}")
    return changes
