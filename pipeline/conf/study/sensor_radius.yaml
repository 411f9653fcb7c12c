# study=sensor_radius: the price of not knowing (cleaning time over full-map lane_tour's from
# the same start, median over rooms) against the sensor's radius, for the best online planners
# (frontier is the best at radius 1 on suite:dev, the replanning lane tour at radius 4:
# benchmarks/LOG.md) and the learned online cleaner, 3 seeds of random starts (issue 27). A grid.
defaults:
  - /study_common@_here_
  - _self_
name: sensor_radius
definition:
  _target_: studies.sensor_radius.SensorRadiusStudy
radii: [1, 2, 4, 8, full]
planners: [frontier, lane_replan, cleaner_online]
# At radius full a policy trained for unknown rooms cannot read the full map: its full-map
# counterpart stands in for it there.
full_map:
  cleaner_online: cleaner
seeds: [0, 1, 2]
# The rooms (never living20 or suite:test for choosing settings; this is a measurement).
suite: dev
max_rooms: 12
reference: lane_tour
n_trials: null
