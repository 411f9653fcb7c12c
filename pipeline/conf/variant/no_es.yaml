# Ablation "without ES": TL + DNUT + RS; truncated episodes are learned from too.
name: no_es
elite: false
transforms:
  - _target_: components.transforms.local_view.LocalTileRewards
    window: 3
  - _target_: components.transforms.nearest_dirty.NearestDirty
    # The root config's dnut section (step: the paper recipe's reading; raw: the literal offset).
    metric: ${dnut.metric}
    encoding: ${dnut.encoding}
  - _target_: components.transforms.stacked_shaping.StackedValueShaping
    base: ${shaping.base}
    streak_source: ${shaping.streak_source}
