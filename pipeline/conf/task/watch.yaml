# task=watch: a live window shows watch.planner cleaning env.map step by step (the `watch:`
# section of config.yaml). See pipeline/watch.py.
name: watch
_target_: pipeline.watch.watch_task
