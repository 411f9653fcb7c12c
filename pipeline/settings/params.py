"""The params a tracked run shows: the user-facing resolved config, with readable names (built once, here).

Left out: Hydra's own nodes (``_target_``, ``_partial_``), other tasks' sections,
operational keys (``tracking.*``, ``train.resume``, ``train.progress``, checkpoint
folders). The variant is one param per transform argument, named by the transform's
``short_name``: ``variant.transforms=tl+dnut+rs+es``, ``variant.tl.window=3``,
``variant.dnut.metric=path``, ...; an argument that only repeats another logged key
(``base: ${shaping.base}``) is shown once, under that key; one read from a section that
is not logged on its own (``encoding: ${dnut.encoding}``) is shown resolved, under its
transform's name.
"""

from __future__ import annotations

import re
from typing import Any

from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

#: ``train`` keys that say how a run is operated, not what it computes.
OPERATIONAL = {"resume", "resume_override", "progress", "checkpoint_dir", "checkpoint_every", "collect_threads",
               "update_threads"}


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def transform_name(target: str) -> str:
    """A transform's short name (its class's ``short_name``, else its class name in snake case)."""
    try:
        cls = get_class(target)
    except Exception:  # noqa: BLE001 - an unimportable target still gets a readable name
        return _snake(target.rsplit(".", 1)[-1])
    return getattr(cls, "short_name", None) or _snake(cls.__name__)


def variant_params(cfg: DictConfig) -> dict[str, Any]:
    """``variant.*`` params: name, elite flag, the stack's short names and each transform's arguments."""
    out: dict[str, Any] = {"variant.name": cfg.variant.name, "variant.elite": bool(cfg.variant.elite)}
    short = []
    for node in cfg.variant.transforms:
        name = transform_name(str(node._target_))
        short.append(name)
        for key in node:
            if str(key).startswith("_") or _repeats_logged_key(node, key):
                continue
            value = node[key]
            out[f"variant.{name}.{key}"] = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
    out["variant.transforms"] = "+".join(short)
    return out


#: Config sections logged under their own names: a variant argument interpolated from one of them
#: would repeat it (``dnut`` is not one: its keys are logged as ``variant.dnut.*``).
LOGGED_SECTIONS = ("shaping.",)


def _repeats_logged_key(node: DictConfig, key: str) -> bool:
    if not OmegaConf.is_interpolation(node, key):
        return False
    text = str(node._get_node(key)._value())
    return any(text.startswith("${" + section) for section in LOGGED_SECTIONS)


def _uses_shaping(cfg: DictConfig) -> bool:
    return any(_repeats_logged_key(node, key) for node in cfg.variant.transforms for key in node)


def _section(node: Any, prefix: str, skip: set[str] = frozenset()) -> dict[str, Any]:
    data = OmegaConf.to_container(node, resolve=True) if OmegaConf.is_config(node) else node
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key in skip or str(key).startswith("_"):
            continue
        if isinstance(value, dict):
            out.update(_section(value, f"{prefix}{key}.", skip))
        else:
            out[f"{prefix}{key}"] = value
    return out


def env_params(cfg: DictConfig) -> dict[str, Any]:
    """``env.*``; the generator's settings only when training on generated rooms."""
    skip = set() if str(cfg.env.map) == "generated" else {"generator", "generator_bank"}
    return _section(cfg.env, "env.", skip)


def train_params(cfg: DictConfig) -> dict[str, Any]:
    """Params of a ``task=train`` run."""
    out: dict[str, Any] = {"task": "train", "seed": cfg.seed, "device": cfg.device, **env_params(cfg)}
    out.update(variant_params(cfg))
    if _uses_shaping(cfg):
        out.update(_section(cfg.shaping, "shaping."))
    out["algo.name"] = cfg.algo.name
    out.update(_section(cfg.algo.config, "algo."))
    out.update(_section(cfg.train, "train.", OPERATIONAL))
    if cfg.get("planners") and "policy" in cfg.planners:
        out.update(_section(cfg.planners.policy, "planners.policy."))
    return out


def evaluate_params(settings: Any, max_steps: int) -> dict[str, Any]:
    """Params of a ``task=evaluate`` room run (``settings``: the run's :class:`Settings`; ``max_steps``:
    the cap actually used)."""
    env, ev = settings.env, settings.eval
    start = env.start if env.start_tile is None else list(env.start_tile)
    out: dict[str, Any] = {"task": "evaluate", "seed": settings.seed, "device": settings.device, "env.map": env.map,
                           "env.start": start, "env.block_corner_cutting": env.block_corner_cutting}
    out.update({"eval.episodes": ev.episodes, "eval.max_steps": max_steps, "eval.planners": list(ev.planners)})
    if ev.checkpoint is not None:
        out["eval.checkpoint"] = ev.checkpoint
    out["eval.speed_mps"], out["eval.turn_s"] = ev.time.speed_mps, ev.time.turn_s  # what prices cleaning_time_s
    return out


def planner_params(registry: Any, name: str) -> dict[str, Any]:
    """A planner's own settings from the registry (``planner.<key>``)."""
    entry = registry.settings(name)
    return {} if entry is None else {"planner.name": name, **_section(entry, "planner.")}
