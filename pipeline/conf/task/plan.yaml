# @package _global_
# task=plan: play plan.planner on env.map (a built-in room or a map file) once and write its
# path as poses in the map's frame (metres, radians) to path.csv and path.yaml in the run
# folder (hydra.run.dir). See pipeline/plan.py and docs/maps.md ("Paths for a robot").
task:
  name: plan
  _target_: pipeline.plan.plan_task
env:
  start: fixed
