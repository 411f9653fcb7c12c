# study=table1: every planner and the trained policy on living20 and every built-in room
# (Table I beside the paper's numbers). A grid over maps; the policy is study.checkpoint,
# or (null) one trained here once: variant=all on env.map, seed 0.
defaults:
  - /study_common@_here_
  - _self_
name: table1
definition:
  _target_: studies.table1.Table1Study
maps: [living20, empty5x5, kitchen12x8, bedroom10x14, office16x24, apartment24x32, corridor4x30, lshaped14x18]
planners: [random, zigzag, greedy, tour, boustrophedon]
checkpoint: null
episodes: 3
n_trials: null
