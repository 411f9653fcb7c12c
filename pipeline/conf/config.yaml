# The root config of `python -m pipeline.run`. Public keys (a contract): task, variant, algo,
# env.map, env.n_envs, env.max_steps, train.frames, seed, train.resume, train.init_from,
# tracking.uri, shaping.base, eval.planners, eval.episodes, eval.checkpoint, eval.speed_mps, eval.turn_s,
# plan.planner, study (a group: none, shaping, ...).
defaults:
  - task: train
  - variant: all
  - algo: ppo
  - planners: registry
  - study: none
  - _self_

seed: 0
device: cpu

env:
  # A built-in room, a map file, or `generated` (a bank of generated rooms, one drawn per reset).
  # The default is the paper recipe's training room: 5x5 rooms with 1-tile furniture (below),
  # from a random start tile and heading (docs/RESULTS.md, "Table I"). The paper's literal reading,
  # the empty 5x5 with a fixed start: +experiment=paper_literal.
  map: generated
  n_envs: 512
  max_steps: 500
  # env.start (fixed: each map's own start; random: a tile and heading drawn at every reset;
  # or a tile [row,col]) is set by the task: random for task=train, fixed for the others.
  block_corner_cutting: false
  # What the robot knows of the room (docs/sensor.md). radius: full, the whole map from the
  # start (the paper's setting, and the env exactly as before the sensor); or a range in tiles
  # (1: the 8 tiles one move reaches, a bumper and a short range; 4: about 2 m of lidar at
  # 0.5 m tiles): the robot sees what a ray reaches and builds its known map ("known") as it
  # goes. metric: lidar (every tile the disc of that radius reaches into), euclidean (the
  # tiles whose centre it holds: radius 1 sees no diagonal) or chebyshev (a square).
  sensor:
    radius: full
    metric: lidar
  rewards:
    dirty: 0.0
    clean: -1.0
    obstacle: -2.0
    per_turn: -0.5
  # Used when env.map=generated: 256 rooms of 5x5 tiles, 15% of the floor 1-tile furniture.
  generator:
    _target_: components.env.maps.generator.RoomGenerator
    height: [5, 5]
    width: [5, 5]
    furniture_density: 0.15
    furniture_size: 1
  generator_bank: 256

shaping:
  base: 1.5
  # What RS's streak reads: tile (the tile reward alone: a turn onto a dirty tile keeps the streak)
  # or reward (tile + turn, so every turn breaks it). tile is the paper recipe's reading, chosen
  # on suite:dev (docs/RESULTS.md, "The recipe"); +experiment=paper_literal sets reward.
  streak_source: tile

# DNUT (the nearest dirty tile) in the variants that use it. encoding: step (the first move
# of a shortest path there, and the path distance squashed to [0, 1)), bounded (straight-line
# direction and squashed distance) or raw (the paper's literal offset in tiles); metric: path
# (around obstacles) or euclidean. step is the paper recipe's reading, measured in
# docs/RESULTS.md; +experiment=paper_literal sets raw.
dnut:
  metric: path
  encoding: step

train:
  # Frame budget (a cap; the paper recipe stops at train.episodes first, ~1.6M frames).
  frames: 4000000
  # Solved (components/training/reports/solved.py): a greedy check on the training rooms cleans every
  # episode, within this many steps on average when set (26 suits empty5x5, optimum 24); each
  # run records summary/solved and summary/frames_to_solve of its first solve.
  target_steps: null
  # Stop at the first solve (null: when target_steps is set, else train the whole budget).
  stop_when_solved: null
  # Stop once this many training episodes have ended (null: none): the paper's 50,000
  # (Fig. 10 also reports 10,000).
  episodes: 50000
  # Wall-time cap in seconds (null: none; the recipe takes about 2 minutes on 2 cores).
  max_seconds: null
  resume: false
  # A resume whose settings (env, variant, algo, shaping, seed, train budget) or map content
  # differ from the checkpoint's is refused, naming the differences; true resumes anyway.
  resume_override: false
  init_from: null
  checkpoint_dir: checkpoints
  checkpoint_every: 10
  eval_every: 2
  # torch's intra-op threads while collecting (and in the greedy checks), and in the learning
  # update (null: what torch found). Collection steps small tensors, where threads cost more
  # than they give (measured: a batch 81 against 99 ms on a busy 2-core machine); the update's
  # large minibatches use them. OMP_NUM_THREADS alone does not pin the count: numba's first
  # parallel region resets it, so the loop sets it at every phase.
  collect_threads: 1
  update_threads: null
  # Who steps the envs (docs/training.md, "Training on more cores or machines"): single (this
  # process, between updates), sync (train.workers processes, each with env.n_envs / workers
  # rows and its own seed; the update waits for all of them: PPO stays on-policy), async
  # (the same, each worker's batch learned as it comes while the others go on collecting:
  # its policy lag is logged as collect/policy_lag_mean), or ray (the workers are Ray actors:
  # see the ray section below).
  collector: single
  workers: 2
  # PPO on the batches of asynchronous collection (async, or ray with ray.sync=false), whose
  # weights are an update or two old: none (PPO as on-policy, the default: measured best) or
  # decoupled (clip around the learner's policy, weight each sample by its probability ratio
  # to the collecting one: slower on empty5x5, docs/training.md). sync and single never need it.
  lag_correction: none
  # Cap of those greedy checks (null: just past target_steps, else 4 steps a tile).
  eval_max_steps: null
  progress: true
  # Zero-shot evaluation after training: these maps, the policy beside these planners.
  eval_maps: [living20]
  eval_planners: [random, zigzag, boustrophedon, cleaner]
  # The registry entries that play the freshly trained policy there: the first is Table I's
  # ALL(PPO) row and the run's zeroshot/* metrics (policy: argmax), the others add rows
  # (policy_sample: the same policy sampling its actions).
  eval_policies: [policy, policy_sample]
  # Start of that evaluation: fixed (each room's own start, as Table I) or random.
  eval_start: fixed
  # Episodes per planner in that evaluation (a sampling policy differs from episode to episode).
  eval_episodes: 3
  # Behaviour cloning on a planner's paths before PPO (null: none; see pipeline/train/warm_start.py
  # and +experiment=cleaner): {planner: tour, rooms: 48, epochs: 30, batch_size: 1024, lr: 0.003},
  # optionally dagger_rounds (rounds of DAgger after cloning: the clone drives, the planner
  # labels; with planner_settings.recover=order for the tour) and dagger_epochs.
  warm_start: null

# train.collector=ray: the Ray cluster (pip install -e '.[ray]'). address: null starts a local
# Ray for the run; 'auto' joins the cluster this machine is part of (ray start --head, then
# ray start --address=HEAD:6379 on the others), or ray://HEAD:10001. sync: wait for every
# worker's batch (as train.collector=sync) or learn each as it comes (as async).
# cpus_per_worker: the CPUs each worker asks the cluster for.
ray:
  address: null
  sync: false
  cpus_per_worker: 1

eval:
  planners: [random, zigzag, greedy, tour, boustrophedon, cleaner]
  episodes: 1
  checkpoint: null
  # Episode cap of task=evaluate: null = auto, i.e. env.max_steps when given on the command
  # line, else max(env.max_steps, max_steps_per_tile x reachable tiles) so large rooms fit.
  max_steps: null
  max_steps_per_tile: 50
  pictures: true
  # With env.map=suite:<name>: evaluate only the suite's first N rooms (null: all).
  max_rooms: null
  # With a suite: play all rooms at once, one batched env per planner (each room with its
  # own cap; the same numbers for deterministic planners; several times faster; progress
  # per planner, not per room).
  batched: false
  # Every report's cleaning_time_s = distance_m / speed_mps + rotations x turn_s (rotations:
  # 45-degree units), what a robot pays for a path. Defaults of a typical home robot: it
  # cleans at about 0.3 m/s (iRobot's Create 2, a Roomba, drives at up to 0.5 m/s and cleans
  # slower), and spins in place at about 90-100 degrees/s (0.2 m/s a wheel, 0.235 m apart)
  # and slows and starts again at each turn: 0.5 s per 45 degrees (0.15 m of driving).
  speed_mps: 0.3
  turn_s: 0.5

watch:
  # task=watch: a planner of the registry (policy: the trained one at eval.checkpoint).
  planner: zigzag
  # Starting speed in steps per second (+ and - change it in the window).
  fps: 8
  # Pixels a tile (null: fits the map in about 640 pixels).
  cell: null
  paused: false
  # Scripted look: pause after this many steps, write the window's picture here, close.
  stop_after: null
  screenshot: null

plan:
  # task=plan: the planner of the registry whose path is written as poses (policy: the
  # trained one at eval.checkpoint). cleaner (the shipped learned policy) took less cleaning
  # time than zigzag on all 7 rooms measured (docs/maps.md, "Paths for a robot").
  planner: cleaner

tracking:
  uri: sqlite:///mlflow.db
  experiment: cleaning-robot
  # Appended to the run name <algo>-<variant>-<map>-s<seed> (studies add their trial number).
  run_suffix: ""
  # Shown name of a training run instead of its run key (null: the key); studies name their
  # trials' runs by what varies (ablation-no_es-s0). More tags for the run (studies: study, trial).
  run_name: null
  tags: {}
  # Evaluation runs (task=evaluate, training runs' baselines): one run per room, a child per planner.
  eval_experiment: ${tracking.experiment}-evaluate
  # Artefact root of new experiments (null: beside a local store, e.g. ./mlartifacts next to mlflow.db).
  artifacts: null
  # CPU, memory and disk as system/* metrics, sampled every 10 s (off by default: MLflow lists
  # them first on a run's page, and a run shorter than 10 s has none, a row of NaN in the compare view).
  system_metrics: false
  # Register each training run's policy as <model_prefix>-<algo>-<variant> in the model registry.
  register_model: true
  # A run that learned nothing (0 finished episodes, ES kept no data, weights unchanged) is
  # tagged learned_nothing and not registered, unless this is true.
  register_untrained: false
  model_prefix: cleaning-robot

hydra:
  job:
    chdir: false
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
