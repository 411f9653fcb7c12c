# Ablation "without RS": TL + DNUT + ES.
name: no_rs
elite: true
transforms:
  - _target_: components.transforms.local_view.LocalTileRewards
    window: 3
  - _target_: components.transforms.nearest_dirty.NearestDirty
    # The root config's dnut section (step: the paper recipe's reading; raw: the literal offset).
    metric: ${dnut.metric}
    encoding: ${dnut.encoding}
  - _target_: components.transforms.elite_set.EliteSet
