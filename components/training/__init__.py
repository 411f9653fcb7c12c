"""Training: PPO, DQN and Dueling DQN from TorchRL parts, one shared loop, checkpoints."""
