"""The ``study`` group: which study, on which Optuna storage, how many trials, how workers stay alive."""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from components.training.run_state.resume import flat_changes, flat_settings, learning_settings
from components.tracking.store_guard import sqlite_tables
from pipeline.settings.env import instantiate_node
from pipeline.settings.errors import ConfigError, boolean, booleans_as_shipped, optional_positive_int, positive_int

#: Optuna storages a study may use.
STORAGE_SCHEMES = ("sqlite", "postgresql")
#: ``study.*`` keys that say how a study is run, not what its trials compute.
STUDY_OPERATIONAL = ("name", "storage", "n_trials", "max_trials", "heartbeat_s", "grace_s", "max_retry",
                     "experiment", "figures")
#: ``eval.*`` keys that change a trial's numbers (its zero-shot cap and cleaning-time prices).
EVAL_RECIPE = ("max_steps", "max_steps_per_tile", "speed_mps", "turn_s")
#: The study group's files: a study's ``true``/``false`` keys there take only booleans.
STUDY_CONF = Path(__file__).resolve().parents[1] / "conf" / "study"


@dataclass(frozen=True)
class StudySettings:
    """The ``study`` group (``pipeline/conf/study/<name>.yaml``).

    Attributes:
        name: the study's name (also the Optuna study's).
        storage: the Optuna storage URL.
        n_trials: trials this command adds (None: a grid's remaining points).
        max_trials: stop once the study holds this many finished trials (None: no cap).
        heartbeat_s, grace_s, max_retry: worker liveness (see ``pipeline/conf/study_common.yaml``).
        experiment: the MLflow experiment of the parent run and its trials.
        figures: write the study's figures and Optuna's plots.
        zero_shot_map: the map the trials' policies play zero-shot (None: none).
        recipe: what makes its trials comparable (:func:`study_recipe`), kept with the study.
        section: the whole ``study`` section, resolved (the parent run's settings).
        definition: the study's definition (``study.definition._target_``): its space, trials, figures.
        config: the composed config the definition derives each trial's config from.
    """

    name: str
    storage: str
    n_trials: int | None
    max_trials: int | None
    heartbeat_s: int
    grace_s: int
    max_retry: int
    experiment: str
    figures: bool
    zero_shot_map: str | None
    recipe: Mapping[str, Any]
    section: Mapping[str, Any]
    definition: Any
    config: DictConfig


def check_storage_url(url: str, mlflow_uri: str) -> str:
    """``url``'s scheme if it is an Optuna storage this project can open (and not the MLflow store)."""
    scheme = url.split(":", 1)[0].split("+", 1)[0]
    if scheme not in STORAGE_SCHEMES or "://" not in url:
        raise ConfigError(f"study.storage: expected sqlite:///FILE or postgresql://user:pass@host:port/db, got {url!r}")
    driver = url.split("://", 1)[0].partition("+")[2] or "psycopg"  # SQLAlchemy 2.1's default: psycopg 3
    if scheme == "postgresql" and importlib.util.find_spec(driver) is None:
        raise ConfigError(f"study.storage: a postgresql:// storage needs the {driver} package; install it with "
                          "pip install -e '.[postgres]'")
    if _same_database(url, mlflow_uri) or (scheme == "sqlite" and holds_mlflow_tables(_sqlite_file(url))):
        raise ConfigError(f"study.storage: expected a database of its own, got the MLflow store {url!r} "
                          "(tracking.uri, or a file holding MLflow's tables); Optuna's tables would be written "
                          "into it. Use a file of its own such as sqlite:///optuna.db")
    return scheme


def study_recipe(resolved: Mapping[str, Any], extends: tuple[str, ...] = ()) -> dict[str, Any]:
    """What makes one command's trials comparable with another's, flattened (``{"train.frames": ...}``).

    The settings every trial learns from (``env``, ``variant``, ``algo``, ``shaping``, ``dnut``, the
    ``train`` budget: those a resume compares too, less the sampler's ``seed``), what prices its
    evaluation (``eval.max_steps``, ...; the planner registry) and the study's own keys, less the
    operational ones and those the study lets a later command change (``extends``: more seeds,
    another search range).
    """
    out = {k: v for k, v in learning_settings(resolved).items() if k != "seed"}
    out.update({f"eval.{k}": v for k, v in (resolved.get("eval") or {}).items() if k in EVAL_RECIPE})
    out.update(flat_settings(resolved.get("planners") or {}, "planners"))
    study = {k: v for k, v in (resolved.get("study") or {}).items() if k not in (*STUDY_OPERATIONAL, *extends)}
    out.update(flat_settings(study, "study"))
    return out


def recipe_changes(stored: Mapping[str, Any], now: Mapping[str, Any]) -> list[str]:
    """``key: stored -> now`` for each recipe setting that differs (empty: the same study): changed values
    first, then keys only one side has (the generator's, when ``env.map`` moves to or from ``generated``)."""
    changes = flat_changes(stored, now)
    return sorted(changes, key=lambda c: "(unset)" in c)


def changed_study(name: str, storage: str, changes: list[str], taken: set[str]) -> ConfigError:
    """The one-line refusal of a command whose recipe differs from the stored study's."""
    n = 2
    while f"{name}-{n}" in taken:
        n += 1
    shown = "; ".join(changes[:6]) + (f"; and {len(changes) - 6} more" if len(changes) > 6 else "")
    return ConfigError(f"study.name: study {name!r} in {storage} was run with other settings ({shown}); its "
                       f"trials would not compare with this command's. study.name={name}-{n} starts a new study "
                       "with these settings, or give the stored ones again")
def _sqlite_file(url: str) -> str | None:
    """The real path of a ``sqlite:///`` URL's file (None: in memory, or not SQLite)."""
    if not url.startswith("sqlite:///"):
        return None
    path = url[len("sqlite:///"):].split("?", 1)[0]
    return None if path in ("", ":memory:") else os.path.realpath(path)


def _same_database(url: str, mlflow_uri: str) -> bool:
    """Whether two database URLs name one database (SQLite: one file, whatever the spelling)."""
    mine, theirs = _sqlite_file(url), _sqlite_file(mlflow_uri)
    if mine is not None or theirs is not None:
        return mine == theirs
    return url.rstrip("/") == mlflow_uri.rstrip("/")


def holds_mlflow_tables(path: str | None) -> bool:
    """Whether the SQLite file at ``path`` exists and holds MLflow's tables (read-only look)."""
    return path is not None and {"experiments", "runs"} <= sqlite_tables(path)


def _definition(cfg: DictConfig) -> Any:
    definition = instantiate_node(cfg.study.definition, f"study={cfg.study.name}")
    if not callable(getattr(definition, "run_trial", None)):
        raise ConfigError(f"study.definition: expected a study definition (a pipeline.study.definition."
                          f"StudyDefinition), got {type(definition).__name__}")
    return definition


def load_study(cfg: DictConfig, mlflow_uri: str) -> StudySettings:
    """The checked ``study`` group; the definition checks its own keys (``definition.check``)."""
    s = cfg.study
    booleans_as_shipped(s, _shipped_study(str(s.name)), "study")
    definition = _definition(cfg)
    definition.check(cfg)
    n = s.n_trials
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ConfigError(f"study.n_trials: expected a positive integer or null (a grid: all of it), got {n!r}")
    if n is None and definition.grid(cfg) is None:
        raise ConfigError(f"study.n_trials: study={s.name} searches, so it needs a number, got null")
    url = str(s.storage)
    check_storage_url(url, mlflow_uri)
    heartbeat, grace = positive_int(s.heartbeat_s, "study.heartbeat_s"), positive_int(s.grace_s, "study.grace_s")
    if grace <= heartbeat:
        raise ConfigError(f"study.grace_s: expected more than study.heartbeat_s ({heartbeat}), got {grace}")
    zero = s.get("zero_shot_map")
    positive_int(s.get("zero_shot_steps_per_tile", 10), "study.zero_shot_steps_per_tile")
    resolved = OmegaConf.to_container(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"]), resolve=True)
    return StudySettings(
        name=str(s.name), storage=url, n_trials=n, max_trials=optional_positive_int(s.max_trials, "study.max_trials"),
        heartbeat_s=heartbeat, grace_s=grace, max_retry=int(s.max_retry), experiment=str(s.experiment),
        figures=boolean(s.figures, "study.figures"), zero_shot_map=str(zero) if zero else None,
        recipe=study_recipe(resolved, tuple(getattr(definition, "extends", ()))),  # type: ignore[arg-type]
        section=OmegaConf.to_container(s, resolve=True), definition=definition, config=cfg)  # type: ignore[arg-type]


def _shipped_study(name: str) -> dict[str, Any]:
    """The keys of ``study=<name>`` as shipped (its file over ``study_common.yaml``); empty for a study of elsewhere."""
    files = [STUDY_CONF.parent / "study_common.yaml", STUDY_CONF / f"{name}.yaml"]
    shipped = OmegaConf.merge(*(OmegaConf.load(f) for f in files if f.is_file()))
    return {k: v for k, v in OmegaConf.to_container(shipped).items() if k != "defaults"}  # type: ignore[union-attr]
