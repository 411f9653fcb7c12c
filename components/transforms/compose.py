"""The paper's five variants as transform stacks, one word each.

``make_transforms("all")`` gives a ``Compose`` to wrap a ``CleaningEnv`` in:

    env = TransformedEnv(CleaningEnv(load_room("living20"), 4096), make_transforms("all"))

The observation transforms' keys are concatenated, in stack order, into one float32
``"observation"`` ``[N, D]`` (``D`` = 18 for ``all``: 8 tile rewards, 8 heading one-hot,
2 DNUT; 75 for ``original`` on 5x5) by a final ``CatTensors``; the parts are dropped unless
``keep_parts``. The Hydra configs ``pipeline/conf/variant/<name>.yaml`` list the same
stacks; ``make_transforms(hydra.utils.instantiate(cfg.variant.transforms))`` builds them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

from torchrl.envs import CatTensors, Compose, EnvBase, Transform, TransformedEnv

from components.transforms.elite_set import EliteSet
from components.transforms.full_grid import FullGridObservation
from components.transforms.local_view import LocalTileRewards
from components.transforms.nearest_dirty import NearestDirty
from components.transforms.stacked_shaping import StackedValueShaping

T = TypeVar("T", bound=Transform)


@dataclass(frozen=True)
class VariantSpec:
    """Which techniques a variant uses (the paper's ablation, Fig. 9)."""

    name: str
    full_grid: bool = False
    local_view: bool = True
    nearest_dirty: bool = True
    shaping: bool = True
    elite: bool = True


#: The paper's five variants: ALL (TL + DNUT + RS + ES), the original PPO, and one per ablation.
VARIANTS: dict[str, VariantSpec] = {
    "all": VariantSpec("all"),
    "original": VariantSpec("original", full_grid=True, local_view=False, nearest_dirty=False,
                            shaping=False, elite=False),
    "no_dnut": VariantSpec("no_dnut", nearest_dirty=False),
    "no_rs": VariantSpec("no_rs", shaping=False),
    "no_es": VariantSpec("no_es", elite=False),
}


def variant_spec(variant: str | VariantSpec) -> VariantSpec:
    """The spec of a variant given by name (one of ``VARIANTS``) or as a spec."""
    if isinstance(variant, VariantSpec):
        return variant
    if not isinstance(variant, str) or variant not in VARIANTS:
        raise ValueError(f"variant: expected one of {list(VARIANTS)}, got {variant!r}")
    return VARIANTS[variant]


def variant_transforms(variant: str | VariantSpec = "all", *, shaping_base: float = 1.5,
                       dnut_metric: str = "path", dnut_encoding: str = "raw", window: int = 3,
                       max_steps: int | None = None, backend: str = "auto") -> list[Transform]:
    """The transforms of a variant, observation transforms first (no ``CatTensors`` yet).

    Args:
        variant: a name of ``VARIANTS`` or a ``VariantSpec``.
        shaping_base: RS base ``R``.
        dnut_metric, dnut_encoding: ``NearestDirty`` options.
        window: ``LocalTileRewards`` window.
        max_steps: ``EliteSet`` extra truncation (None: the env's cap).
        backend: the observation kernels' backend (``"auto"``, ``"numba"``, ``"torch"``).
    """
    spec = variant_spec(variant)
    out: list[Transform] = []
    if spec.full_grid:
        out.append(FullGridObservation())
    if spec.local_view:
        out.append(LocalTileRewards(window, backend=backend))
    if spec.nearest_dirty:
        out.append(NearestDirty(dnut_metric, dnut_encoding, backend=backend))
    if spec.shaping:
        out.append(StackedValueShaping(shaping_base))
    if spec.elite:
        out.append(EliteSet(max_steps))
    return out


def policy_keys(transforms: Sequence[Transform]) -> list[str]:
    """The observation keys of ``transforms``, in order (those with ``policy_keys``)."""
    keys: list[str] = []
    for t in transforms:
        keys.extend(getattr(t, "policy_keys", ()))
    return keys


def make_transforms(variant: str | VariantSpec | Sequence[Transform] = "all", *,
                    observation_key: str = "observation", keep_parts: bool = False,
                    **options) -> Compose:
    """A ``Compose`` of the variant's transforms ending in ``CatTensors`` -> ``observation_key``.

    Args:
        variant: a variant name (``VARIANTS``), a ``VariantSpec``, or a list of transforms
            (e.g. instantiated from ``pipeline/conf/variant/<name>.yaml``).
        observation_key: the one key the policy reads, float32 ``[N, D]``.
        keep_parts: keep the observation parts (e.g. ``"nearest_dirty"``) beside it.
        **options: ``variant_transforms`` options (only with a name or a spec).

    Raises:
        ValueError: an unknown variant, or a stack with no observation transform.
        TypeError: a list holding something other than a TorchRL ``Transform``.
    """
    if isinstance(variant, (str, VariantSpec)):
        transforms = variant_transforms(variant, **options)
    else:
        if options:
            raise TypeError(f"expected no options with a list of transforms, got {sorted(options)}")
        transforms = list(variant)
        for t in transforms:
            if not isinstance(t, Transform):
                raise TypeError(f"expected TorchRL Transform instances, got {type(t).__name__}")
    keys = policy_keys(transforms)
    if not keys:
        raise ValueError("expected at least one observation transform (FullGridObservation, LocalTileRewards, "
                         f"NearestDirty), got {[type(t).__name__ for t in transforms]}")
    cat = CatTensors(in_keys=keys, out_key=observation_key, del_keys=not keep_parts, sort=False)
    return Compose(*transforms, cat)


def benchmark_env(gmap, n_envs: int, variant: str = "all", *, observation_only: bool = True,
                  seed: int = 0) -> TransformedEnv:
    """The benchmark case ``batched+tl+dnut``: a ``CleaningEnv`` under ``variant``'s stack.

    ``observation_only`` (the case): the observation transforms and ``CatTensors`` alone,
    for ``"all"`` TL + path-distance DNUT; False adds RS and ES (the training stack).
    """
    from components.env.env import CleaningEnv

    transforms = variant_transforms(variant)
    if observation_only:
        transforms = [t for t in transforms if policy_keys([t])]
    return TransformedEnv(CleaningEnv(gmap, n_envs, seed=seed), make_transforms(transforms))


def find_transform(env: EnvBase, cls: type[T]) -> T | None:
    """The first transform of type ``cls`` in ``env``'s stack (e.g. the ``EliteSet``), or None."""
    while isinstance(env, TransformedEnv):
        for t in _flatten(env.transform):
            if isinstance(t, cls):
                return t
        env = env.base_env
    return None


def _flatten(transform: Transform) -> list[Transform]:
    if isinstance(transform, Compose):
        return [leaf for t in transform for leaf in _flatten(t)]
    return [transform]
