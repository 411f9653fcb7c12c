# ALL(PPO), the paper's proposed method: TL + DNUT + RS + ES.
# `transforms` is instantiated in order and handed to
# components.transforms.compose.make_transforms, which appends CatTensors -> "observation".
# `elite: true` tells the learner to drop transitions marked "elite" = False (EliteSet.mark).
name: all
elite: true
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
  - _target_: components.transforms.elite_set.EliteSet
