# Ablation "without ES": TL + DNUT + RS; truncated episodes are learned from too.
name: no_es
elite: false
transforms:
  - _target_: components.transforms.local_view.LocalTileRewards
    window: 3
  - _target_: components.transforms.nearest_dirty.NearestDirty
    metric: path
    encoding: raw
  - _target_: components.transforms.stacked_shaping.StackedValueShaping
    base: ${shaping.base}
