# Ablation "without DNUT": TL + RS + ES.
name: no_dnut
elite: true
transforms:
  - _target_: components.transforms.local_view.LocalTileRewards
    window: 3
  - _target_: components.transforms.stacked_shaping.StackedValueShaping
    base: ${shaping.base}
    streak_source: ${shaping.streak_source}
  - _target_: components.transforms.elite_set.EliteSet
