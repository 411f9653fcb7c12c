# study=algorithms: PPO against DQN and Dueling DQN on env.map (Fig. 5), every seed. A grid.
defaults:
  - /study_common@_here_
  - _self_
name: algorithms
definition:
  _target_: studies.algorithms.AlgorithmsStudy
algos: [ppo, dqn, dueling_dqn]
seeds: [0, 1, 2]
n_trials: null
# DQN needs more frames than PPO's default budget to show its curve.
frames: 600000
# The table's "first greedy check within N steps" (read from the checks; 26 suits 5x5).
solve_steps: 26
