# @package _global_
# task=watch: a live window shows watch.planner cleaning env.map step by step (the `watch:`
# section of config.yaml). See pipeline/watch.py.
task:
  name: watch
  _target_: pipeline.watch.watch_task
env:
  start: fixed
