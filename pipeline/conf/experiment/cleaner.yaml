# @package _global_
# The learned cleaner: `python -m pipeline.run +experiment=cleaner`.
# variant=cleaner (egocentric maps, dirt distances, a mask of legal moves, a metres cost)
# read by the MoveScorer network, PPO on generated rooms with random starts.
defaults:
  - override /variant: cleaner
env:
  map: generated
  n_envs: 1024
  max_steps: 2000
  start: random
  generator:
    height: [8, 24]
    width: [8, 24]
    partitions: [0, 4]
    furniture_density: [0.0, 0.2]
    furniture_size: [1, 3]
  generator_bank: 256
algo:
  config:
    frames_per_batch: 16384
    minibatch_size: 4096
    epochs: 2
    lr: 0.0001
    entropy_coeff: 0.001
    # The actor keeps its cloned weights while PPO fits the critic to it: actor updates after
    # cloning were measured to trade distance for turns (benchmarks/LOG.md). Lower this
    # (with a larger train.frames) to let PPO move the actor.
    critic_warmup: 1000000
    networks:
      _target_: components.training.move_scorer.ScorerNetworks
      window: 7
      hidden: [32, 32]
      context: 16
      critic_hidden: [128, 128]
      # A CNN over the coarse maps in the context network (channels; [] = an MLP reads them).
      map_cnn: []
      # A fixed logit penalty per 45-degree turn when acting (cloning fits the learned scores
      # alone). 1.6 chosen on suite:dev: rotations at or below Zigzag's, distance ~0.94x.
      turn_penalty: 1.6
train:
  frames: 500000
  target_steps: null
  episodes: null
  max_seconds: 1800
  eval_every: 0
  checkpoint_every: 20
  eval_maps: [living20]
  eval_planners: [zigzag, boustrophedon]
  eval_episodes: 1
  # Behaviour cloning on the LKH tour's paths in every training room, then PPO. The teacher's
  # tour charges 0.2 tile extra per move that is not east-west (row_bias 2000; the registry's
  # tour uses 100): a straighter tour to clone, measured on suite:dev (benchmarks/LOG.md).
  warm_start:
    planner: tour
    planner_settings:
      row_bias: 2000
    rooms: 256
    epochs: 40
    batch_size: 1024
    lr: 0.003
tracking:
  run_suffix: ""
