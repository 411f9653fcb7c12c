# PPO (the paper's choice). `trainer` is called as trainer(obs_dim, action_spec, config, device=...).
name: ppo
trainer:
  _target_: components.training.ppo.PPOTrainer
  _partial_: true
config:
  _target_: components.training.ppo.PPOConfig
  frames_per_batch: 8192
  minibatch_size: 4096
  epochs: 2
  lr: 0.003
  gamma: 0.99
  lmbda: 0.95
  clip_epsilon: 0.2
  entropy_coeff: 0.01
  critic_coeff: 0.5
  max_grad_norm: 1.0
  hidden: [64, 64]
  # relu: torch's CPU tanh costs 25x a relu here, and PPO learns as fast (measured).
  activation: relu
  # Frames during which only the critic learns (0: the actor learns from the start).
  critic_warmup: 0
  # Weight of KL(policy || the actor as it was when it started learning), e.g. a behaviour
  # clone; 0 = plain PPO.
  anchor_coeff: 0.0
