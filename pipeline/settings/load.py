"""The config layer's front door: a composed Hydra config in, checked and typed :class:`Settings` out.

:func:`load_settings` checks every key a run reads, once, before any work starts: a bad value
stops here with one :class:`~pipeline.settings.errors.ConfigError` line naming the key, and
nothing is written anywhere. :func:`prepare` then checks what the task about to run needs of
the world (its room and planners; the tracking store answers; a resumed run's checkpoint
matches this command), the store and resume checks living beside their state in
:mod:`components.tracking.store_guard` and :mod:`pipeline.settings.resume`.
The tasks receive the settings and never read the ``DictConfig`` again.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from components.env.maps.grid_map import GridMap
from components.env.maps.loader import READERS
from components.env.maps.suites import get_suite, is_suite
from pipeline.settings.env import GENERATED, EnvSettings, load_env, training_maps
from pipeline.settings.errors import ConfigError
from pipeline.settings.evaluate import (EvalSettings, PlanSettings, WatchSettings, check_checkpoint_variant,
                                        load_eval, load_plan, load_watch)
from pipeline.settings.learning import AlgoSettings, VariantSettings, check_shaping, load_algo, load_variant
from pipeline.settings.params import train_params
from pipeline.settings.planners import PlannerRegistry, load_registry
from pipeline.settings.resume import ResumePoint, resume_point
from pipeline.settings.study import StudySettings, load_study
from pipeline.settings.tracking import TrackingSettings, load_tracking, open_store
from pipeline.settings.train import TrainSettings, load_train

log = logging.getLogger(__name__)
#: Device types this project runs on (the env has a numba kernel for CPU, torch elsewhere).
DEVICE_TYPES = ("cpu", "cuda", "mps")
#: Seeds feed torch, NumPy and Optuna's samplers (NumPy's legacy RandomState: below 2**32).
MAX_SEED = 2**32 - 1


def check_seed(value: object) -> int:
    """``value`` if it is an integer in ``0..MAX_SEED``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError(f"seed: expected an integer >= 0, got {value!r}")
    if value > MAX_SEED:
        raise ConfigError(f"seed: expected an integer >= 0 and below 2**32 ({MAX_SEED + 1}: torch, NumPy and "
                          f"Optuna's samplers take it), got {value}")
    return value


def _unavailable(kind: str) -> str | None:
    """Why ``kind`` cannot be used by this torch build, or None when it can."""
    if kind == "cuda" and not torch.cuda.is_available():
        build = "a CPU-only build" if torch.version.cuda is None else f"a CUDA {torch.version.cuda} build"
        return f"torch {torch.__version__} is {build} and sees no CUDA GPU"
    mps = getattr(torch.backends, "mps", None)
    if kind == "mps" and not (mps is not None and mps.is_available()):
        return f"torch {torch.__version__} has no usable MPS device here"
    return None


def check_device(value: object) -> str:
    """``value`` if it names a device type this torch build can use (``cpu``, ``cuda[:N]``, ``mps``)."""
    wrong = ConfigError(f"device: expected one of {list(DEVICE_TYPES)} (cuda:N for a GPU), got {value!r}")
    if not isinstance(value, str):
        raise wrong
    try:
        device = torch.device(value)
    except (RuntimeError, ValueError):
        raise wrong from None
    if device.type not in DEVICE_TYPES:
        raise wrong
    why = _unavailable(device.type)
    if why is not None:
        raise ConfigError(f"device: expected 'cpu' here ({why}), got {value!r}; for a GPU install torch "
                          "for your CUDA first (README, GPU)")
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise ConfigError(f"device: expected cuda:0..cuda:{torch.cuda.device_count() - 1}, got {value!r}")
    return value


#: The tasks of ``pipeline/conf/task/`` and whether they write to the tracking store.
TRACKED_TASKS = {"train": True, "evaluate": True, "plan": False, "watch": False}


@dataclass(frozen=True)
class Settings:
    """One run's settings, every section checked and typed.

    Attributes:
        task: ``train``, ``evaluate``, ``plan``, ``watch`` (a study runs instead when ``study`` is set).
        entry: the task's entry function (``task._target_``).
        seed, device: the shared keys.
        env, variant, algo, train, eval, plan, watch, planners, tracking: the sections.
        shaping_base: ``shaping.base``, checked (the variants read it through their transforms).
        study: the study group, or None (``study=none``).
        variant_given: whether ``variant=`` was given on the command line.
        maps: the training rooms (``task=train`` only).
        resume: the run ``train.resume=true`` continues (its checkpoint read and its lock held;
            found by :func:`prepare`).
        resolved: the config as plain values (checkpoints, ``config.yaml``, resume checks).
        train_params: the params a training run shows in MLflow.
        prepared: whether :func:`prepare` has run (the store is open, the resume found).
        room: the one room ``env.map`` names, loaded by :func:`prepare` for ``evaluate`` (not a
            suite), ``plan`` and ``watch``.
    """

    task: str
    entry: str
    seed: int
    device: str
    env: EnvSettings
    variant: VariantSettings
    algo: AlgoSettings
    shaping_base: float
    train: TrainSettings
    eval: EvalSettings
    plan: PlanSettings
    watch: WatchSettings
    planners: PlannerRegistry
    tracking: TrackingSettings
    study: StudySettings | None
    variant_given: bool
    maps: tuple[GridMap, ...]
    resume: ResumePoint | None
    resolved: Mapping[str, Any]
    train_params: Mapping[str, Any]
    prepared: bool = False
    room: GridMap | None = None

    @property
    def run_key(self) -> str:
        """``<algo>-<variant>-<map>-s<seed>[<tracking.run_suffix>]``: the run name and checkpoint folder.

        Later runs of the same key are named ``<key>-r2``, ``<key>-r3``, ... (:mod:`pipeline.runs.tracking`).
        """
        return f"{self.algo.name}-{self.variant.name}-{Path(self.env.map).stem}-s{self.seed}{self.tracking.run_suffix}"


def command_line_keys(cfg: DictConfig, overrides: Sequence[str] | None = None) -> set[str]:
    """The keys given on the command line: those of ``overrides``, else of the config's own ``hydra``
    node (Hydra's compose API with ``return_hydra_config=True``), else none."""
    if overrides is None:
        node = cfg.get("hydra") if isinstance(cfg, DictConfig) else None
        overrides = list(node.overrides.task) if node is not None and "overrides" in node else []
    return {str(o).split("=", 1)[0].lstrip("+~") for o in overrides}


def resolved_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config as plain containers, without Hydra's own ``hydra`` node."""
    own = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    return OmegaConf.to_container(own, resolve=True)  # type: ignore[return-value]


def load_settings(cfg: DictConfig | Settings, *, study: bool = True, overrides: Sequence[str] | None = None,
                  ) -> Settings:
    """Check and type the whole config (settings pass through unchanged).

    Args:
        cfg: the composed config.
        study: read the ``study`` group (False: the config's task alone, as a study's trial
            runs it, whatever ``study=`` says).
        overrides: the command line's overrides (``@hydra.main`` hands them over; None: the
            config's own ``hydra`` node, if any). An evaluation's cap and a checkpoint's
            variant depend on what was given there.

    Raises:
        ConfigError: the first bad value, in one line naming its key.
        MapError, FileNotFoundError: a bad or missing map file.
    """
    if isinstance(cfg, Settings):
        return cfg
    given = command_line_keys(cfg, overrides)
    seed, device = check_seed(cfg.get("seed")), check_device(cfg.get("device"))
    task = str(cfg.task.name)
    env = load_env(cfg.env, device, max_steps_given="env.max_steps" in given)
    algo = load_algo(cfg.algo)
    registry = load_registry(cfg.get("planners"), block_corner_cutting=env.block_corner_cutting, seed=seed,
                             checkpoint=None if cfg.eval.get("checkpoint") is None else str(cfg.eval.checkpoint),
                             device=device)
    tracking = load_tracking(cfg.tracking)
    study_name = str(cfg.study.get("name", "none")) if study else "none"
    shaping_base = check_shaping(cfg.shaping)  # under its own name, before the variant that reads it
    settings = Settings(
        task=task, entry=str(cfg.task._target_), seed=seed, device=device, env=env, variant=load_variant(cfg.variant),
        algo=algo, shaping_base=shaping_base,
        train=load_train(cfg.train, registry.names, algo.frames_per_batch,
                         check_folder=task == "train" or study_name != "none", ray=cfg.get("ray"),
                         n_envs=env.n_envs, algo=algo.name),
        eval=load_eval(cfg.eval, registry.names), plan=load_plan(cfg.get("plan"), registry.names),
        watch=load_watch(cfg.watch, registry.names), planners=registry, tracking=tracking,
        study=None if study_name == "none" else load_study(cfg, tracking.uri),
        variant_given="variant" in given,
        maps=training_maps(env, seed) if task == "train" and study_name == "none" else (),
        resume=None, resolved=resolved_config(cfg), train_params=train_params(cfg))
    return settings


def _task_room(settings: Settings) -> GridMap | None:
    """What the task about to run needs of the settings: its room (loaded), its planners (built once)."""
    if settings.study is not None or settings.task == "train":
        return None
    env, names, room = settings.env, _planners_of(settings), None
    if settings.task == "evaluate" and is_suite(env.map):
        get_suite(env.map)  # an unknown suite is a MapError naming the suites
    elif env.map == GENERATED or is_suite(env.map):
        raise ConfigError(f"env.map: task={settings.task} expected a built-in room or a map file "
                          f"({', '.join(READERS)}), got {env.map!r}")
    else:
        room = env.room()
    if "policy" in names:
        trained = check_checkpoint_variant(settings.eval.checkpoint, settings.variant.name, settings.variant_given)
        if trained is not None and trained != settings.variant.name:
            log.info("policy: using the checkpoint's variant=%s (its observations)", trained)
    settings.planners.build(names)  # a planner that refuses its settings stops now, not mid-evaluation
    return room


def _planners_of(settings: Settings) -> tuple[str, ...]:
    return {"evaluate": settings.eval.planners, "plan": (settings.plan.planner,),
            "watch": (settings.watch.planner,)}.get(settings.task, ())


def prepare(settings: Settings) -> Settings:
    """The checks of what the task about to run needs, just before the work: its room exists and its
    planners can be built; the tracking store opens (a new SQLite store's tables are made); and
    ``train.resume`` finds its run, locks it and matches its checkpoint (:attr:`Settings.resume`).
    Calling it again changes nothing.

    Raises:
        ConfigError: a room, planner, store or resume the task cannot use.
        MapError, FileNotFoundError: a bad or missing map file.
    """
    from dataclasses import replace

    if settings.prepared:
        return settings
    settings = replace(settings, room=_task_room(settings))
    if settings.study is not None or TRACKED_TASKS.get(settings.task, False):
        open_store(settings.tracking)
    if settings.task == "train" and settings.study is None and settings.train.resume:
        found = resume_point(settings.tracking, settings.train, settings.run_key, settings.resolved, settings.maps)
        return replace(settings, resume=found, prepared=True)
    return replace(settings, prepared=True)


__all__ = ["ConfigError", "Settings", "load_settings", "prepare"]
