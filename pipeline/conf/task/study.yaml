# An Optuna study over shaping.base (see pipeline/study.py and the `study:` section).
name: study
_target_: pipeline.study.study_task
