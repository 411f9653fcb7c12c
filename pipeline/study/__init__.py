"""``study=<name>``: the runner of the studies in ``studies/`` (Optuna storage, MLflow parent and trials).

- ``task.py``: the entry (:func:`study_task`) and the study's parent run.
- ``definition.py``: what a study gives the runner (``StudyDefinition``) and gets per trial.
- ``grid.py``: how many trials a command runs; a grid's points; the sampler's seed.
- ``objective.py``: Optuna's objective around a trial: its runs, end state and numbers.
- ``storage.py``, ``stale.py``: the Optuna storage; trials whose worker died.
- ``summary.py``, ``note.py``: what a study leaves: figures, tables, the parent's description.
"""
