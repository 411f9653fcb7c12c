# study=ablation: the paper's five variants x seeds on env.map (Fig. 9), then zero-shot on
# zero_shot_map (Fig. 10: tiles left; Fig. 11: the paths side by side). A grid: nothing searched.
defaults:
  - /study_common@_here_
  - _self_
name: ablation
definition:
  _target_: studies.ablation.AblationStudy
variants: [original, no_dnut, no_rs, no_es, all]
seeds: [0, 1, 2]
n_trials: null
# The paper trains 10,000 episodes; null here keeps train.target_steps (stop once solved).
target_steps: null
zero_shot_map: living20
zero_shot_episodes: 3
