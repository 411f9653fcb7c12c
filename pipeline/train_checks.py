"""Checks ``task=train`` makes before an MLflow run or a checkpoint exists.

A value found bad only after the training (an unknown zero-shot map, ``checkpoint_every=0``,
a checkpoint folder that cannot be written) would waste the whole run and leave a run in the
store that says nothing true. Each check raises :class:`~pipeline.errors.ConfigError`: one
line naming the key, what was expected and what was given.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from omegaconf import DictConfig, ListConfig

from components.env.maps.errors import MapError
from components.env.maps.loader import load_map
from pipeline.errors import ConfigError, positive_int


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


def _names(value: object, key: str, what: str) -> list[str]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (ListConfig, list, tuple)) or not all(isinstance(v, str) and v for v in value):
        raise ConfigError(f"{key}: expected a list of {what}, got {value!r}")
    return [str(v) for v in value]


def check_eval_settings(cfg: DictConfig) -> None:
    """``train.eval_maps``, ``train.eval_planners``, ``train.eval_episodes``: the zero-shot evaluation's."""
    t = cfg.train
    for name in _names(t.eval_maps, "train.eval_maps", "map names or files"):
        try:
            load_map(name)
        except (MapError, FileNotFoundError) as err:
            raise ConfigError(f"train.eval_maps: {err}") from err
    allowed = sorted(n for n in (cfg.get("planners") or {}) if n != "policy")
    planners = _names(t.eval_planners, "train.eval_planners", f"planner names from {allowed}")
    unknown = [n for n in planners if n not in allowed]
    if unknown:
        raise ConfigError(f"train.eval_planners: unknown planner {unknown[0]!r}; expected names from {allowed}")
    if len(set(planners)) != len(planners):
        raise ConfigError(f"train.eval_planners: expected each planner once, got {planners}")
    positive_int(t.eval_episodes, "train.eval_episodes")
    _check_eval_policies(cfg)


def _check_eval_policies(cfg: DictConfig) -> None:
    """``train.eval_policies`` (``policy`` first, registry entries) and ``train.eval_start``."""
    from pipeline.evaluate_policy import eval_env_config, policy_rows  # the evaluation imports the trainer's parts

    rows = policy_rows(cfg)
    registry = sorted(cfg.get("planners") or {})
    unknown = [n for n in rows if n not in registry]
    if unknown:
        raise ConfigError(f"train.eval_policies: unknown registry entry {unknown[0]!r}; expected names from "
                          f"{registry} (policy first; policy_sample: the same policy sampling)")
    eval_env_config(cfg)


def check_train_config(cfg: DictConfig) -> None:
    """Everything of ``cfg.train`` that can be judged before the run: cadences, folders, evaluation."""
    t = cfg.train
    positive_int(t.checkpoint_every, "train.checkpoint_every")
    every = t.eval_every
    if isinstance(every, bool) or not isinstance(every, int) or every < 0:
        raise ConfigError(f"train.eval_every: expected an integer >= 0 (0: no greedy checks), got {every!r}")
    seconds = t.max_seconds
    if seconds is not None and (isinstance(seconds, bool) or not isinstance(seconds, (int, float))
                                or not seconds >= 0):
        raise ConfigError(f"train.max_seconds: expected a number of seconds >= 0 or null, got {seconds!r}")
    writable_folder(str(t.checkpoint_dir), "train.checkpoint_dir")
    check_eval_settings(cfg)
