# study=sizes: the original full-grid PPO against TL+DNUT (variant=all) on empty square
# rooms from 3x3 to 7x7 (Fig. 6). Solved: greedy within optimum + 2 steps. A grid.
defaults:
  - /study_common@_here_
  - _self_
name: sizes
definition:
  _target_: studies.sizes.SizesStudy
variants: [original, all]
sizes: [3, 4, 5, 6, 7]
seeds: [0]
n_trials: null
frames: 400000
