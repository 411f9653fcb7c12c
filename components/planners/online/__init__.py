"""Online planners: they see only the known map that the env's range sensor builds.

- :class:`~components.planners.online.frontier.FrontierPlanner`: the nearest known dirty
  tile, else the nearest frontier (Yamauchi 1997).
- :class:`~components.planners.online.bastar.BAStarPlanner`: boustrophedon motions until
  blocked, then the shortest path to the best backtracking point (BA*, Viet et al. 2013).
- :class:`~components.planners.online.lane_replan.ReplanningLaneTourPlanner`: the lane
  tour over the known dirty tiles, replanned as the map grows.

``docs/planners.md`` describes each with its reference.
"""
