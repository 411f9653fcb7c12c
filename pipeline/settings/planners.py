"""The ``planners`` registry: every name ``eval.planners``, ``plan.planner`` and ``watch.planner`` may give.

Each entry of ``pipeline/conf/planners/registry.yaml`` is a ``_target_`` factory called with
a :class:`~components.planners.base.PlannerContext`; its other keys are the factory's
keyword arguments. Add one with ``+planners.NAME._target_=...``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from components.evaluation.runner import Policy
from components.planners.base import PlannerContext
from pipeline.settings.errors import ConfigError, booleans_as_shipped

#: The registry as shipped: its ``true``/``false`` arguments take only booleans.
REGISTRY_FILE = Path(__file__).resolve().parents[1] / "conf" / "planners" / "registry.yaml"


@dataclass(frozen=True)
class PlannerRegistry:
    """The planner registry and the context every factory is called with.

    Attributes:
        entries: name -> the entry, resolved to plain values (``_target_`` and arguments).
        context: diagonal rule, seed, ``eval.checkpoint`` and device.
    """

    entries: Mapping[str, Mapping[str, Any]]
    context: PlannerContext

    @property
    def names(self) -> list[str]:
        return sorted(self.entries)

    def settings(self, name: str) -> Mapping[str, Any] | None:
        """The entry of ``name`` (what makes two evaluations of it the same), or None."""
        return self.entries.get(name)

    def with_settings(self, name: str, overrides: Mapping[str, Any]) -> PlannerRegistry:
        """This registry with ``overrides`` laid over the entry of ``name`` (a warm start's teacher)."""
        if not overrides or name not in self.entries:
            return self
        merged = OmegaConf.to_container(OmegaConf.merge(dict(self.entries[name]), dict(overrides)), resolve=True)
        return dataclasses.replace(self, entries={**self.entries, name: merged})

    def build(self, names: Sequence[str], checkpoint: str | None = None) -> dict[str, Policy]:
        """A fresh planner for each of ``names`` (``checkpoint`` stands in for ``eval.checkpoint``).

        Raises:
            ConfigError: an unknown name, or a planner that refuses its settings.
        """
        ctx = self.context if checkpoint is None else dataclasses.replace(self.context, checkpoint=str(checkpoint))
        planners: dict[str, Policy] = {}
        for name in names:
            if name not in self.entries:
                raise ConfigError(f"eval.planners: unknown planner {name!r}; expected names from {self.names}")
            try:
                planners[name] = instantiate(dict(self.entries[name]), _partial_=True)(ctx)
            except (ValueError, TypeError) as err:
                raise ConfigError(f"planner {name!r}: {err}") from err
        return planners


def load_registry(section: DictConfig | None, *, block_corner_cutting: bool, seed: int, checkpoint: str | None,
                  device: str) -> PlannerRegistry:
    """The ``planners`` section as a registry (nothing is built here).

    Raises:
        ConfigError: a planner argument that is ``true``/``false`` as shipped given as
            anything else (``planners.tour.disk_cache=no``).
    """
    entries = {} if section is None else OmegaConf.to_container(section, resolve=True)
    booleans_as_shipped(entries, _shipped_registry(), "planners")
    ctx = PlannerContext(block_corner_cutting=block_corner_cutting, seed=seed, checkpoint=checkpoint, device=device)
    return PlannerRegistry(entries=entries, context=ctx)  # type: ignore[arg-type]


@lru_cache(maxsize=1)
def _shipped_registry() -> dict[str, Any]:
    return OmegaConf.to_container(OmegaConf.load(REGISTRY_FILE))  # type: ignore[return-value]
