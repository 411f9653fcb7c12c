# Ablation "without RS": TL + DNUT + ES.
name: no_rs
elite: true
transforms:
  - _target_: components.transforms.local_view.LocalTileRewards
    window: 3
  - _target_: components.transforms.nearest_dirty.NearestDirty
    metric: path
    encoding: raw
  - _target_: components.transforms.elite_set.EliteSet
