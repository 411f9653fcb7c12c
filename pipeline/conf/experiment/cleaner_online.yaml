# @package _global_
# The learned online cleaner, for rooms the robot has never seen: `python -m pipeline.run +experiment=cleaner_online`.
# variant=cleaner with the range sensor on (env.sensor.radius 4, lidar): every input reads the
# known map only (docs/sensor.md, docs/observations.md). The actor is first cloned from a
# privileged teacher, the full-map LKH tour (row_bias 2000), which sees the whole room while
# the student sees what it has seen; then PPO on the paper's reward plus 3 per second of
# cleaning time (TimeCost), the actor held near the clone by a KL anchor (the RL stage of
# +experiment=cleaner_rl). Measured in benchmarks/LOG.md ("Unknown rooms, learned"), run in two
# stages (the clone, then this from its checkpoint with critic_warmup 200k and 3M frames): on
# suite:test, 3 seeds, every room cleaned at radius 1 and 4 with no collision; 1.033x the
# replanning lane tour's cleaning time at radius 4, 1.000x at radius 1; the RL
# stage 0-0.8% faster than its clone (the issue's aim, 5%, is missed).
defaults:
  - cleaner_rl
env:
  sensor:
    radius: 4
    metric: lidar
