"""The paper's techniques as pluggable TorchRL transforms (SPEC sections 4-6).

One transform per module: ``FullGridObservation`` (the original PPO input),
``LocalTileRewards`` (TL), ``NearestDirty`` (DNUT), ``StackedValueShaping`` (RS) and
``EliteSet`` (ES); ``compose.make_transforms`` builds the paper's five variants.
"""

from components.transforms.compose import (
    VARIANTS,
    VariantSpec,
    find_transform,
    make_transforms,
    policy_keys,
    variant_spec,
    variant_transforms,
)
from components.transforms.elite_set import EliteSet
from components.transforms.full_grid import FullGridObservation
from components.transforms.local_view import LocalTileRewards
from components.transforms.nearest_dirty import NearestDirty
from components.transforms.stacked_shaping import StackedValueShaping

__all__ = [
    "VARIANTS",
    "EliteSet",
    "FullGridObservation",
    "LocalTileRewards",
    "NearestDirty",
    "StackedValueShaping",
    "VariantSpec",
    "find_transform",
    "make_transforms",
    "policy_keys",
    "variant_spec",
    "variant_transforms",
]
