# Beyond the paper: the learned cleaner (issue "a learned cleaner that beats Zigzag").
# Egocentric maps instead of DNUT's offset, a mask of legal moves, a reward term for metres.
# Train it with the recipe `+experiment=cleaner`, which also picks the MoveScorer network.
# `variant=all` stays exactly the paper's method.
name: cleaner
elite: false
# Reward per second of cleaning time (TimeCost, last below): 0 = off, as in the recipe's clone;
# +experiment=cleaner_rl sets 3.0 for its RL stage.
time_cost: 0.0
transforms:
  # The 7x7 window of tile rewards and the heading one-hot (the scorer's per-move patches).
  - _target_: components.transforms.local_view.LocalTileRewards
    window: 7
  # Moves to the nearest dirty tile from the robot and from each neighbour.
  - _target_: components.transforms.dirt_distance.DirtDistance
  # Dirt and obstacle shares in 5x5 blocks of 3x3 and 9x9 tiles around the robot.
  - _target_: components.transforms.coarse_maps.CoarseMaps
    scales: [3, 9]
    window: 5
  # Legal moves: the policy's MaskedCategorical never picks a move into an obstacle.
  - _target_: components.transforms.move_mask.MoveMask
  # TorchRL's ActionMask: the env's action spec follows the mask (random actions too).
  - _target_: torchrl.envs.ActionMask
  - _target_: components.transforms.distance_cost.DistanceCost
    weight: 0.2
  # Seconds of cleaning time (metres at eval.speed_mps, turns at eval.turn_s) as a reward
  # term, for an RL stage that learns on what a robot pays; 0 = off (the recipe's clone).
  - _target_: components.transforms.time_cost.TimeCost
    weight: ${variant.time_cost}
    speed_mps: ${eval.speed_mps}
    turn_s: ${eval.turn_s}
