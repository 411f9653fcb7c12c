# study=shaping: Optuna TPE over the stacked-value base R (the paper set R = 1.5 by hand).
# Each trial trains on every seed of study.seeds; its score uses unshaped numbers only (R
# changes the shaped return's scale): frames until the greedy policy solves env.map, as a
# share of train.frames (budget + 1 when never), plus (1 - zero-shot coverage) on
# zero_shot_map (suite:dev: the mean over its first zero_shot_rooms rooms; never living20 or
# suite:test, which report the results). Lower is better. The pruner reads the greedy checks during training.
defaults:
  - /study_common@_here_
  - _self_
name: shaping
definition:
  _target_: studies.shaping.ShapingStudy
n_trials: 16
seeds: [0, 1, 2]
base_low: 1.0
base_high: 3.0
# Run the paper's R = 1.5 as the first trial of a new study.
paper_first: true
# Then these R values, before the sampler's picks (e.g. [1.0, 1.25]: weaker stacking than the paper's).
first_values: []
# Solved: a greedy check cleans env.map within this many steps (empty5x5: optimum 24). Read from
# the checks: each seed trains its whole budget (train.episodes), so the zero-shot rooms see the
# policy the recipe ships.
target_steps: 26
# Cap of the greedy checks, so an unsolved policy still reports how far it got.
eval_max_steps: 100
zero_shot_map: suite:dev
zero_shot_rooms: 4
zero_shot_episodes: 3
# MedianPruner: prune a trial whose greedy check is worse than the median of earlier trials at
# the same frame count, once n_startup_trials have finished and past n_warmup_frames.
pruner:
  n_startup_trials: 4
  n_warmup_frames: 40000
