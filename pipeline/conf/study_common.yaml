# Keys every study shares (pulled in by each study's defaults list as /study_common@_here_;
# kept out of the study/ folder, so it is not listed as a study).
# Optuna storage: a SQLite file by default (the same command continues the same study);
# postgresql://user:pass@host:port/db lets many workers, on one machine or many, share it.
storage: sqlite:///optuna.db
# Trials this command adds (Optuna's n_trials, per worker); null: until the study is complete.
n_trials: 8
# Stop once the study holds this many finished trials, whoever ran them (null: no cap).
max_trials: null
seeds: [0]
# Worker liveness: a RUNNING trial whose heartbeat is older than grace_s is marked FAILED by
# the next worker that looks, and retried (same parameters) up to max_retry times.
heartbeat_s: 10
grace_s: 60
max_retry: 2
# MLflow experiment of the parent run (one per study) and its nested trial runs.
experiment: ${tracking.experiment}-${study.name}
# Write the study's figures, table and Optuna's plots (to the run folder and the parent run).
figures: true
# Zero-shot episodes of a trial end after this many steps a reachable tile (living20: 3,410),
# unless eval.max_steps is given: a policy that needs more has not learned to clean, and an
# untrained one would wander to eval.max_steps_per_tile's cap (17,050 steps on living20).
zero_shot_steps_per_tile: 10
