"""The ``train`` section: budgets, cadences, the zero-shot evaluation after training, a warm start."""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from components.env.env import STARTS
from components.env.maps.errors import MapError
from components.env.maps.loader import load_map
from components.training.imitation.behaviour_cloning import CloneConfig
from components.training.collectors.parallel import MODES
from pipeline.settings.errors import (ConfigError, boolean, choice, names, non_negative_int, number,
                                      optional_positive_int, positive_int)

#: ``train.lag_correction``: PPO on asynchronous batches (``components.training.collectors.lag_correction``).
LAG_CORRECTIONS = ("none", "decoupled")
#: The registry entry that plays the freshly trained policy: Table I's row and ``zeroshot/*``.
POLICY = "policy"


@dataclass(frozen=True)
class WarmStartSettings:
    """``train.warm_start``: behaviour cloning on a planner's paths before RL.

    Attributes:
        planner: the teacher (a planner registry name).
        planner_settings: laid over the teacher's registry entry for the warm start only.
        rooms: how many training rooms the teacher plays.
        clone: epochs, batch size and learning rate of the cloning.
        dagger_rounds: rounds of DAgger after cloning (the clone drives, the teacher labels).
        dagger_epochs: epochs of each DAgger refit.
    """

    planner: str
    planner_settings: Mapping[str, Any]
    rooms: int
    clone: CloneConfig
    dagger_rounds: int
    dagger_epochs: int


@dataclass(frozen=True)
class TrainSettings:
    """The ``train`` section (see ``pipeline/conf/config.yaml`` for every key's meaning)."""

    frames: int
    target_steps: float | None
    stop_when_solved: bool | None
    episodes: int | None
    max_seconds: float | None
    resume: bool
    resume_override: bool
    init_from: str | None
    checkpoint_dir: Path
    checkpoint_every: int
    eval_every: int
    collect_threads: int | None
    update_threads: int | None
    eval_max_steps: int | None
    progress: bool
    eval_maps: tuple[str, ...]
    eval_planners: tuple[str, ...]
    eval_policies: tuple[str, ...]
    eval_start: str
    eval_episodes: int
    warm_start: WarmStartSettings | None
    collector: str = "single"
    workers: int = 1
    ray_address: str | None = None
    ray_sync: bool = False
    ray_cpus: float = 1.0
    lag_correction: str = "none"


def writable_folder(value: object, key: str) -> Path:
    """``value`` as a folder this process can create and write in (nothing is left behind).

    The nearest folder that exists is written to with a temporary file: a read-only mount,
    a full disk or a path through a regular file all fail here, whoever the user is (root
    passes every permission test).
    """
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{key}: expected a folder path, got {value!r}")
    path = Path(value).expanduser().absolute()
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir():
        raise ConfigError(f"{key}: expected a folder, got {value!r} ({str(existing)!r} is a file)")
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as err:
        raise ConfigError(f"{key}: expected a folder that can be written, got {value!r} "
                          f"({str(existing)!r}: {err.strerror or err})") from err
    return path


def _checkpoint_dir(value: object, check: bool) -> Path:
    if check:
        writable_folder(value, "train.checkpoint_dir")
    return Path(str(value))  # as given: checkpoint paths in results and tags stay relative when it is


def _optional_boolean(value: object, key: str) -> bool | None:
    if value is not None and not isinstance(value, bool):
        raise ConfigError(f"{key}: expected true, false or null, got {value!r}")
    return value


def _eval_maps(value: object) -> tuple[str, ...]:
    found = names(value, "train.eval_maps", "map names or files", empty=True)
    for name in found:
        try:
            load_map(name)
        except (MapError, FileNotFoundError) as err:
            raise ConfigError(f"train.eval_maps: {err}") from err
    return found


def _eval_policies(value: object, registry: list[str]) -> tuple[str, ...]:
    rows = names(value, "train.eval_policies", "registry entries, policy first")
    if rows[0] != POLICY:
        raise ConfigError(f"train.eval_policies: expected {POLICY!r} first, then other registry entries that "
                          f"play the trained policy (e.g. policy_sample), each once, got {list(rows)}")
    unknown = [n for n in rows if n not in registry]
    if unknown:
        raise ConfigError(f"train.eval_policies: unknown registry entry {unknown[0]!r}; expected names from "
                          f"{registry} (policy first; policy_sample: the same policy sampling)")
    return rows


def load_warm_start(node: Any, registry: list[str]) -> WarmStartSettings | None:
    """``train.warm_start``: None when it is null or names no planner."""
    if not node or not node.get("planner"):
        return None
    planner = str(node.planner)
    if planner not in registry:
        raise ConfigError(f"train.warm_start.planner: expected one of {registry}, got {planner!r}")
    settings = node.get("planner_settings") or {}
    settings = OmegaConf.to_container(settings, resolve=True) if OmegaConf.is_config(settings) else dict(settings)
    try:
        clone = CloneConfig(epochs=int(node.get("epochs", 30)), batch_size=int(node.get("batch_size", 1024)),
                            lr=float(node.get("lr", 3e-3)))
    except (ValueError, TypeError) as err:
        raise ConfigError(f"train.warm_start: {err}") from err
    return WarmStartSettings(
        planner=planner, planner_settings=settings, rooms=positive_int(node.get("rooms", 48), "train.warm_start.rooms"),
        clone=clone, dagger_rounds=non_negative_int(node.get("dagger_rounds", 0) or 0, "train.warm_start.dagger_rounds"),
        dagger_epochs=positive_int(node.get("dagger_epochs", clone.epochs), "train.warm_start.dagger_epochs"))


def _collection(t: DictConfig, ray: Any, n_envs: int, algo: str, frames_per_batch: int) -> dict[str, Any]:
    """``train.collector``, ``train.workers`` and the ``ray`` section, checked against the env's rows."""
    mode = choice(t.get("collector", "single"), "train.collector", MODES)
    workers = positive_int(t.get("workers", 1), "train.workers")
    ray = ray or {}
    address = ray.get("address")
    if address is not None and (not isinstance(address, str) or not address):
        raise ConfigError(f"ray.address: expected null (start a local Ray) or a cluster address such as "
                          f"'auto' or 'ray://head:10001', got {address!r}")
    out = {"collector": mode, "workers": workers, "ray_address": address,
           "lag_correction": choice(t.get("lag_correction", "none"), "train.lag_correction", LAG_CORRECTIONS),
           "ray_sync": boolean(ray.get("sync", False), "ray.sync"),
           "ray_cpus": number(ray.get("cpus_per_worker", 1.0), "ray.cpus_per_worker", minimum=0.01)}
    if mode == "single":
        return out
    if algo != "ppo":
        raise ConfigError(f"train.collector={mode}: expected algo=ppo (parallel collection sends PPO's policy "
                          f"to the workers), got algo={algo}; use train.collector=single")
    if n_envs % workers:
        raise ConfigError(f"train.workers: expected a divisor of env.n_envs ({n_envs}: each worker steps an equal "
                          f"share of the rows), got {workers}")
    if frames_per_batch % n_envs:
        raise ConfigError(f"algo.config.frames_per_batch: expected a multiple of env.n_envs ({n_envs}) with "
                          f"train.collector={mode} (every worker steps whole rows), got {frames_per_batch}")
    return out


def load_train(t: DictConfig, registry: list[str], frames_per_batch: int, *, check_folder: bool = True,
               ray: Any = None, n_envs: int = 1, algo: str = "ppo") -> TrainSettings:
    """The checked ``train`` section.

    Args:
        t: the section.
        registry: the planner registry's names.
        frames_per_batch: the algorithm's batch (a budget smaller than one is refused).
        check_folder: check that ``train.checkpoint_dir`` can be written (the tasks that train).
        ray: the ``ray`` section (``train.collector=ray``'s cluster).
        n_envs, algo: ``env.n_envs`` and ``algo``'s name, which parallel collection must fit.
    """
    frames = positive_int(t.frames, "train.frames")
    if frames < frames_per_batch:
        raise ConfigError(f"train.frames: expected at least one batch of algo.config.frames_per_batch "
                          f"({frames_per_batch}) frames, got {frames}; raise train.frames or lower "
                          "algo.config.frames_per_batch")
    baselines = names(t.eval_planners, "train.eval_planners",
                      f"planner names from {[n for n in registry if n != POLICY]}", empty=True,
                      allowed=[n for n in registry if n != POLICY], noun="planner")
    return TrainSettings(
        frames=frames, target_steps=number(t.target_steps, "train.target_steps", minimum=0, allow_none=True),
        stop_when_solved=_optional_boolean(t.get("stop_when_solved"), "train.stop_when_solved"),
        episodes=optional_positive_int(t.get("episodes"), "train.episodes"),
        max_seconds=number(t.max_seconds, "train.max_seconds", minimum=0, allow_none=True, what="a number of seconds"),
        resume=boolean(t.resume, "train.resume"), resume_override=boolean(t.get("resume_override", False),
                                                                          "train.resume_override"),
        init_from=None if t.init_from is None else str(t.init_from),
        checkpoint_dir=_checkpoint_dir(t.checkpoint_dir, check_folder),
        checkpoint_every=positive_int(t.checkpoint_every, "train.checkpoint_every"),
        eval_every=non_negative_int(t.eval_every, "train.eval_every", "0: no greedy checks"),
        collect_threads=optional_positive_int(t.get("collect_threads", 1), "train.collect_threads"),
        update_threads=optional_positive_int(t.get("update_threads"), "train.update_threads"),
        eval_max_steps=optional_positive_int(t.eval_max_steps, "train.eval_max_steps"),
        progress=boolean(t.progress, "train.progress"),
        eval_maps=_eval_maps(t.eval_maps), eval_planners=baselines,
        eval_policies=_eval_policies(t.get("eval_policies", [POLICY]), registry),
        eval_start=choice(t.get("eval_start", "fixed"), "train.eval_start", STARTS),
        eval_episodes=positive_int(t.eval_episodes, "train.eval_episodes"),
        warm_start=load_warm_start(t.get("warm_start"), registry), **_collection(t, ray, n_envs, algo, frames_per_batch))
