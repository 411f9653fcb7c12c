# @package _global_
# The paper read literally, as this project first built it: `python -m pipeline.run +experiment=paper_literal`.
# One empty 5x5 room with a fixed start (top-left, facing east), DNUT as the raw offset
# (d_row, d_col) to the nearest dirty tile, RS's streak broken by every turn, training stopped once the greedy policy cleans
# the room within 26 steps. It solves 5x5 but cannot clean living20 by argmax: it pushes
# into a wall that DNUT points through (docs/RESULTS.md, "Why the literal reading fails").
env:
  map: empty5x5
  start: fixed
dnut:
  encoding: raw
shaping:
  streak_source: reward
train:
  frames: 400000
  target_steps: 26
  episodes: null
  max_seconds: 240
