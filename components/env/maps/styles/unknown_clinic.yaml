# A ROS map_server occupancy grid of a clinic (docs/maps.md): 21 m x 9 m at 0.05 m a pixel:
# a waiting corridor with two benches, three treatment rooms on each side, 1 m doors.
image: unknown_clinic.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
