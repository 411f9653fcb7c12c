"""What a policy learns from and with: the variant (its transform stack) and the algorithm."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf
from torchrl.envs import Transform

from components.transforms.stacked_shaping import check_base
from pipeline.settings.env import instantiate_node
from pipeline.settings.errors import ConfigError, boolean


@dataclass(frozen=True)
class VariantSettings:
    """The ``variant`` group: the observation and reward transforms, in order.

    Attributes:
        name: the variant's name (``all``, ``cleaner``, ...).
        elite: whether the learner keeps only finished episodes (ES).
        transforms: each transform's ``_target_`` node, resolved to plain values.
    """

    name: str
    elite: bool
    transforms: tuple[Mapping[str, Any], ...]

    def make_transforms(self) -> list[Transform]:
        """A fresh instance of every transform (each env needs its own: they keep state)."""
        return [instantiate(dict(node)) for node in self.transforms]


@dataclass(frozen=True)
class AlgoSettings:
    """The ``algo`` group.

    Attributes:
        name: ``ppo``, ``dqn``, ``dueling_dqn``.
        config: the algorithm's hyper-parameters (its config dataclass, instantiated).
        trainer: ``trainer(obs_dim, action_spec, config, device=...)`` makes the trainer.
    """

    name: str
    config: Any
    trainer: Callable[..., Any]

    @property
    def frames_per_batch(self) -> int:
        return int(getattr(self.config, "frames_per_batch", 1))


def load_variant(section: DictConfig) -> VariantSettings:
    """The checked ``variant`` group: every transform is built once here, so a bad argument stops now."""
    name = str(section.name)
    nodes = tuple(OmegaConf.to_container(node, resolve=True) for node in section.transforms)
    variant = VariantSettings(name=name, elite=boolean(section.elite, "variant.elite"),
                              transforms=nodes)  # type: ignore[arg-type]
    try:
        variant.make_transforms()
    except Exception as err:  # noqa: BLE001 - Hydra wraps a constructor's refusal; the user gets one line
        cause = getattr(err, "__cause__", None) or err
        raise ConfigError(f"variant={name}: {cause}") from err
    return variant


def load_algo(section: DictConfig) -> AlgoSettings:
    """The checked ``algo`` group (its config and trainer factory instantiated)."""
    name = str(section.name)
    config = instantiate_node(section.config, f"algo={name}")
    for field in dataclasses.fields(config) if dataclasses.is_dataclass(config) else ():
        if isinstance(field.default, bool):  # a true/false setting: "no" would read as True
            boolean(getattr(config, field.name), f"algo.config.{field.name}")
    trainer = instantiate_node(section.trainer, f"algo={name}")
    return AlgoSettings(name=name, config=config, trainer=trainer)


def check_shaping(section: DictConfig) -> float:
    """``shaping.base`` under its own name, whatever the variant does with it."""
    try:
        return check_base(section.base)
    except ValueError as err:
        raise ConfigError(f"shaping.{err}") from err
