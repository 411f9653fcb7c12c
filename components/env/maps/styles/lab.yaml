# A ROS map_server occupancy grid of a lab (see docs/maps.md): 18 m x 9 m, 0.1 m a pixel
# (36 x 18 tiles of 0.5 m), four benches and a row of cabinets.
image: lab.pgm
resolution: 0.1
origin: [-1.0, -2.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
