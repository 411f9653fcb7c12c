# A ROS map_server occupancy grid (see docs/maps.md): 8.5 m x 6.5 m, 0.05 m a pixel.
image: flat.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
