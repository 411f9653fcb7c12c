# A ROS map_server occupancy grid of a house (docs/maps.md): 15 m x 12 m at 0.05 m a pixel,
# 0.15 m walls, 0.9 m doors: a living room, kitchen, two bedrooms, a bathroom, a hall;
# a dining table on four legs; unknown outside the walls.
image: unknown_house.pgm
resolution: 0.05
origin: [0.0, 0.0, 0.0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
