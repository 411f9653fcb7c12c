# @package planners
# The planners eval.planners may name. Each entry is a factory called with a
# components.planners.base.PlannerContext (diagonal rule, seed, eval.checkpoint, ...);
# the other keys are its keyword arguments. Add a planner: +planners.NAME._target_=...
random:
  _target_: components.planners.random.RandomPlanner.from_context
  # Chance per step of a new heading with the way ahead free (0: the paper's pure bounce,
  # which can be trapped for ever on an empty square; see RandomPlanner).
  wander: 0.02
zigzag:
  _target_: components.planners.zigzag.ZigzagPlanner.from_context
greedy:
  _target_: components.planners.greedy.GreedyPlanner.from_context
tour:
  _target_: components.planners.tours.tour.TourPlanner.from_context
  # LKH settings (components/planners/tours/tsp.py, LKHSettings): ~2.5 s for 590 tiles.
  runs: 1
  max_trials: 50
  initial_period: 100
  lkh_seed: 1
  # Solver-only length added to each non east-west move (10000 = one tile): fewer turns.
  row_bias: 100
  # Solved tours are kept here (null: $CLEANING_ROBOTS_CACHE/tours or ~/.cache/cleaning-robots/tours).
  cache_dir: null
  disk_cache: true
  # Off the plan (another policy acted): greedy (nearest dirty tile) or order (the tour's
  # first dirty tile: a consistent expert for DAgger).
  recover: greedy
boustrophedon:
  _target_: components.planners.sweeps.boustrophedon.BoustrophedonPlanner.from_context
  # Sweep-line directions tried (columns and/or rows); the cheapest plan is kept.
  axes: [columns, rows]
  # Let a cell be swept with its lanes turned 90 degrees (fewer, longer lanes).
  crosswise: true
  # Metres a 45-degree turn is worth when plans are compared (0: the shortest path).
  turn_weight: 0.05
policy:
  _target_: components.planners.policy.PolicyPlanner.from_context
  # greedy: argmax (deterministic; the paper recipe's policy cleans living20 this way, see
  # docs/RESULTS.md); sample: draw from the policy (seeded), which walks out of any loop.
  mode: greedy
# The same trained policy, sampling its actions (the main job's Table I shows both).
policy_sample:
  _target_: components.planners.policy.PolicyPlanner.from_context
  mode: sample
cleaner:
  # The learned cleaner shipped in the package (components/policies/cleaner.pt, model card
  # components/policies/MODEL_CARD.md): +experiment=cleaner's policy, acting by argmax.
  _target_: components.planners.policy.PolicyPlanner.from_shipped
  name: cleaner
  mode: greedy
lane_tour:
  # Lanes ordered by a time-priced LKH tour, then 2-opt/or-opt on the exact cleaning time
  # (components/planners/tours/lane_tour.py, docs/planners.md): issue 18's turn-pricing teacher.
  _target_: components.planners.tours.lane_tour.LaneTourPlanner.from_context
  # Orders to start from: lane tours rows first / columns first, "tour" (the LKH tile tour),
  # "boustrophedon" (its sweep).
  seeds: [rows, columns]
  # The cleaning time it minimises (keep equal to eval.speed_mps and eval.turn_s).
  speed_mps: 0.3
  turn_s: 0.5
  # Local search (false: the seed orders as solved): longest run or-opt moves, candidate legs
  # a tile, rounds of iterated local search after the first local optimum.
  improve: true
  max_run: 3
  n_near: 10
  kicks: 100
  # LKH settings of the lane tour (and of the tile tour with seed "tour", its row bias).
  runs: 1
  max_trials: 100
  initial_period: 100
  lkh_seed: 1
  tour_row_bias: 2000
# Online planners (components/planners/online/, docs/planners.md): they see only the known
# map of the env's range sensor (env.sensor.radius=R; without a sensor, the whole map).
# speed_mps and turn_s price their searches (keep equal to eval.speed_mps and eval.turn_s).
frontier:
  # The nearest known dirty tile, else the nearest frontier (Yamauchi 1997).
  _target_: components.planners.online.frontier.FrontierPlanner.from_context
  # Tiles of travel a target costs more for each of its 4 neighbours still dirty or unknown:
  # the dirty region is cleaned from its rim, not split (0: the plain nearest tile; chosen on suite:dev).
  edge_weight: 0.5
  speed_mps: 0.3
  turn_s: 0.5
bastar:
  # Boustrophedon motions until blocked, then the best backtracking point (BA*, Viet et al. 2013).
  _target_: components.planners.online.bastar.BAStarPlanner.from_context
  # Lanes along columns (north-south, the paper's) or rows; viet_order: the paper's fixed
  # priority north, south, east, west (false: the lane direction needing the smaller turn
  # first, and keep shifting the way it last shifted).
  axis: columns
  viet_order: false
  # The backtracking point's extra cost per open neighbour (frontier's edge_weight; chosen on suite:dev).
  edge_weight: 1.0
  speed_mps: 0.3
  turn_s: 0.5
lane_replan:
  # The lane tour over the known dirty tiles, replanned when the map grows.
  _target_: components.planners.online.lane_replan.ReplanningLaneTourPlanner.from_context
  seeds: [rows, columns]
  # Fewest steps between two plans made because the map grew (1: whenever it grows).
  replan_every: 1
  # Lanes walked out of each plan (it is made again as the map grows), and the order's
  # solver: fast (nearest neighbour, or-opt and node choice, components/planners/online/gtsp.py)
  # or lkh (lane_tour's LKH; about 20x slower a plan).
  horizon: 3
  solver: fast
  speed_mps: 0.3
  turn_s: 0.5
known_greedy:
  # Online (reads only the known map with env.sensor.radius=R): the nearest known dirty tile,
  # else the nearest frontier, by path; the least turn breaks ties (components/planners/known_greedy.py).
  _target_: components.planners.known_greedy.KnownGreedyPlanner.from_context
cleaner_online:
  # The learned online cleaner shipped in the package (components/policies/cleaner_online.pt,
  # model card components/policies/MODEL_CARD.md): +experiment=cleaner_online's policy, acting by
  # argmax on the known map. Run it with a range sensor (env.sensor.radius=R); with the full
  # map its input does not fit (use cleaner there).
  _target_: components.planners.policy.PolicyPlanner.from_shipped
  name: cleaner_online
  mode: greedy
