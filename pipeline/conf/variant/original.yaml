# The paper's original PPO: every tile's (x, y, r), 3*H*W inputs (75 on 5x5); no RS, no ES.
name: original
elite: false
transforms:
  - _target_: components.transforms.full_grid.FullGridObservation
