# @package _global_
# Train on generated rooms instead of the paper's single 5x5: `python -m pipeline.run +experiment=rooms`.
# Measured (PPO variant=all, 400k frames, seeds 0 and 1, zero-shot with a sampling policy,
# 3 episodes, cap 20 steps a tile; benchmarks/LOG.md):
#   living20        5x5-trained (400k frames): coverage 1.000 / 0.955, all cleaned in 3/3 and 2/3 episodes
#                   rooms:       coverage 1.000 / 1.000, all cleaned in 3/3 and 3/3 episodes
#   apartment24x32  5x5-trained: coverage 0.622 / 0.666;  rooms: 0.807 / 0.868
# so this is the recipe for rooms a policy has never seen.
env:
  map: generated
  start: fixed
  generator:
    height: [5, 12]
    width: [5, 12]
    furniture_density: 0.08
    furniture_size: [1, 3]
  generator_bank: 256
train:
  frames: 400000
  target_steps: null
  episodes: null
  max_seconds: 240
