# DQN (paper Fig. 5): double DQN with a soft-updated target network and a replay buffer.
name: dqn
trainer:
  _target_: components.training.dqn.DQNTrainer
  _partial_: true
config:
  _target_: components.training.dqn.DQNConfig
  frames_per_batch: 2048
  buffer_size: 200000
  batch_size: 1024
  updates_per_batch: 8
  lr: 0.001
  gamma: 0.99
  eps_start: 1.0
  eps_end: 0.05
  eps_frames: 150000
  tau: 0.02
  double_dqn: true
  dueling: false
  hidden: [64, 64]
  activation: relu
  warmup_frames: 8192
