# @package _global_
# task=evaluate: run eval.planners on env.map and write results.json, path_<planner>.png
# and a table to the run folder (hydra.run.dir). See pipeline/evaluate/task.py.
task:
  name: evaluate
  _target_: pipeline.evaluate.evaluate_task
env:
  start: fixed
