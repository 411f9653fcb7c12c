# @package _global_
# Train `algo` on `env.map` with `variant`, then evaluate the policy zero-shot (train.eval_maps).
task:
  name: train
  _target_: pipeline.train.train_task
env:
  # Training episodes start on a random reachable tile with a random heading (the paper
  # recipe; docs/RESULTS.md); the zero-shot evaluation plays each room's own start
  # (train.eval_start). Other tasks play each map's own start (env.start=fixed).
  start: random
