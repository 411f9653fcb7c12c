# @package _global_
# The learned online cleaner, for rooms the robot has never seen: `python -m pipeline.run +experiment=cleaner_online`.
# variant=cleaner with the range sensor on (env.sensor.radius 4, lidar): every input reads the
# known map only (docs/sensor.md, docs/observations.md). The actor is first cloned from a
# privileged teacher, the full-map LKH tour (row_bias 2000), which sees the whole room while
# the student sees what it has seen; then PPO on the paper's reward plus 3 per second of
# cleaning time (TimeCost), the actor held near the clone by a KL anchor (the RL stage of
# +experiment=cleaner_rl). Measured in benchmarks/LOG.md ("Unknown rooms, learned").
defaults:
  - cleaner_rl
env:
  sensor:
    radius: 4
    metric: lidar
