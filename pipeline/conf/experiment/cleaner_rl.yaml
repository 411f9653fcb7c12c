# @package _global_
# The learned cleaner with an RL stage that moves the actor:
# `python -m pipeline.run +experiment=cleaner_rl`.
# The recipe of +experiment=cleaner (clone the straighter LKH tour), then PPO on the paper's
# reward plus 3 per second of cleaning time (TimeCost), the actor held near the clone by a KL
# anchor. Measured against the clone it starts from (benchmarks/LOG.md, "The RL stage"):
# run from the recipe's checkpoint, 4-5% fewer turns and a 0-4% better paper return at the
# same cleaning time (within 0.9%) and 0-0.7% more distance, 3 seeds on suite:dev and
# suite:test; this one-run form, seed 0 on suite:dev: 1.4% fewer turns, 0.3% more time.
# It is not the shipped recipe.
defaults:
  - cleaner
variant:
  time_cost: 3.0
algo:
  config:
    lr: 0.001
    # The recipe's 500k frames of critic-only PPO, and 200k to fit the critic to the new reward.
    critic_warmup: 700000
    anchor_coeff: 0.1
train:
  frames: 3500000
