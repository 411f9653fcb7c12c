"""Classical planners and the trained-policy adapter, all TorchRL-compatible policies.

Each reads the env's tensordict (``"grid"``, ``"position"``, ``"heading"``, ...) and
writes ``"action"`` int64 ``[N]``, so evaluation has one code path for all:

- :class:`~components.planners.random.RandomPlanner`: straight on, a random new heading at obstacles.
- :class:`~components.planners.zigzag.ZigzagPlanner`: boustrophedon rows, finishing leftovers.
- :class:`~components.planners.greedy.GreedyPlanner`: shortest path to the nearest dirty tile.
- :class:`~components.planners.sweeps.boustrophedon.BoustrophedonPlanner`: cells from a sweep line, toured, swept in lanes.
- :class:`~components.planners.tours.tour.TourPlanner`: a near-optimal LKH tour over all tiles.
- :class:`~components.planners.policy.PolicyPlanner`: a trained checkpoint, acting greedily.
"""
