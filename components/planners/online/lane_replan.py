"""Replanning lane tour: the lane tour over the known dirty tiles, made again as the map grows."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from components.env.constants import DIRTY, N_HEADINGS, OBSTACLE
from components.planners.base import PlannerContext, State
from components.planners.online.base import OnlinePlanner, OnlineRow
from components.planners.online.search import UNKNOWN_TARGET, nearest_path
from components.planners.paths import GridGraph
from components.planners.online.gtsp import order_gtsp
from components.planners.tours.lane_tour import _SCALE, LaneNodes, follow_lanes, lane_nodes, solve_gtsp
from components.planners.tours.lanes import INF, STEP_UNITS, Tile, cost_matrix_kernel, decompose_lanes
from components.planners.tours.tsp import LKHSettings

#: Lane axes by seed name (:func:`~components.planners.tours.lanes.decompose_lanes`).
SEEDS: dict[str, int] = {"rows": 0, "columns": 1}
#: How the lane order is solved: the fast heuristic (:mod:`~components.planners.online.gtsp`) or LKH.
SOLVERS = ("fast", "lkh")


def order_known_lanes(graph: GridGraph, lanes: list[tuple[int, tuple[Tile, ...]]], start_state: int,
                      turn_units: int, settings: LKHSettings | None = None) -> tuple[LaneNodes, list[int], int]:
    """The lane poses, the chosen ones in sweep order and the tour's cost in path units.

    The cost matrix is ``order_lanes``'s (every cheapest time-priced path from the start and
    from each lane's end to each lane's start); the order is solved by the fast heuristic
    (:func:`~components.planners.online.gtsp.order_gtsp`), or by LKH when ``settings`` are
    given (:func:`~components.planners.tours.lane_tour.solve_gtsp`). The cost adds each
    lane's straight moves to the travel between lanes, so tours of two decompositions compare.
    """
    nodes = lane_nodes(graph, lanes, turn_units, start_state)
    sources = np.concatenate([[start_state], nodes.exit_state]).astype(np.int64)
    full = cost_matrix_kernel(graph.table, STEP_UNITS, np.int64(turn_units), sources, nodes.entry_tile,
                              nodes.entry_add)
    if (full >= INF).any():  # a lane the known free tiles do not reach (never, with a lidar footprint)
        full = np.where(full >= INF, full[full < INF].max() * 10, full)
    if settings is None:
        chosen = order_gtsp(full[0], full[1:], nodes.cluster)
    else:
        scaled = (full + _SCALE // 2) // _SCALE
        chosen = solve_gtsp(scaled[0], scaled[1:], nodes.cluster, settings)
    travel = int(full[0, chosen[0]]) + sum(int(full[1 + a, b]) for a, b in zip(chosen, chosen[1:]))
    return nodes, chosen, travel + sum(len(tiles) - 1 for _, tiles in lanes) * STEP_UNITS[0]


class ReplanningLaneTourPlanner(OnlinePlanner):
    """The lane tour (``lane_tour``'s lanes and their LKH order) over what the robot knows, replanned.

    At each plan the known dirty tiles are split into straight lanes
    (:func:`~components.planners.tours.lanes.decompose_lanes`, rows first and columns
    first), the lanes and their sweep directions are ordered as a generalised TSP priced
    in cleaning time from the robot's pose (:func:`~components.planners.tours.lane_tour.order_lanes`,
    exact for up to 5 lanes, LKH beyond; every path over known free tiles), and the cheaper
    of the two tours is followed. ``lane_tour``'s local search on the exact cleaning time
    is left out: it costs seconds a plan.

    The plan is made again when the known map has grown (a tile came into view) and at
    least ``replan_every`` steps have passed since the last one, when it is used up and
    when the robot is not where it expects. With no known dirty tile left it drives to the
    nearest frontier (:class:`~components.planners.online.frontier.FrontierPlanner`'s rule).
    A plan costs a search from every lane end (``O(lanes x area)``) and an LKH solve;
    ``benchmarks/planners/online_planners.py`` measures it per step.

    Args:
        block_corner_cutting: the env's diagonal rule.
        seeds: the lane axes tried each plan: ``"rows"`` and/or ``"columns"``.
        replan_every: the fewest steps between two plans made because the map grew (1:
            every time it grows).
        speed_mps, turn_s: the cleaning time the tour and the searches price.
        runs, max_trials, initial_period, lkh_seed: LKH settings of the lane order.
    """

    replan_on_growth = True

    def __init__(self, block_corner_cutting: bool = False, seeds: Sequence[str] = ("rows", "columns"),
                 replan_every: int = 1, speed_mps: float = 0.3, turn_s: float = 0.5, runs: int = 1,
                 max_trials: int = 100, initial_period: int = 100, lkh_seed: int = 1, solver: str = "fast",
                 horizon: int = 3) -> None:
        super().__init__(block_corner_cutting, speed_mps, turn_s)
        names = [seeds] if isinstance(seeds, str) else list(seeds)
        if not names or any(s not in SEEDS for s in names):
            raise ValueError(f"seeds: expected a non-empty list of {list(SEEDS)}, got {seeds!r}")
        if isinstance(replan_every, bool) or not isinstance(replan_every, int) or replan_every < 1:
            raise ValueError(f"replan_every: expected an integer >= 1 (steps), got {replan_every!r}")
        if solver not in SOLVERS:
            raise ValueError(f"solver: expected one of {list(SOLVERS)}, got {solver!r}")
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise ValueError(f"horizon: expected an integer >= 1 (lanes), got {horizon!r}")
        self.solver, self.horizon = solver, horizon
        self.seeds = [SEEDS[s] for s in dict.fromkeys(names)]
        self.replan_every = replan_every
        self.settings = LKHSettings(runs, max_trials, initial_period, lkh_seed, 0)

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "ReplanningLaneTourPlanner":
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def wants_replan(self, row: OnlineRow, step: int) -> bool:
        return step < 0 or step - row.memo.get("planned_at", -self.replan_every) >= self.replan_every

    def lane_tour(self, known: np.ndarray, state: State) -> list[int]:
        """The actions of the cheaper lane tour over the known dirty tiles from ``state`` (empty: none)."""
        dirty = known == DIRTY
        if not dirty.any():
            return []
        graph = GridGraph(known >= OBSTACLE, self.block_corner_cutting)  # paths over known free tiles
        start = graph.flat(state[:2]) * N_HEADINGS + state[2]
        tours = [order_known_lanes(graph, decompose_lanes(dirty, axis), start, self.turn_units,
                                   None if self.solver == "fast" else self.settings) for axis in self.seeds]
        nodes, chosen, _ = min(tours, key=lambda t: t[2])
        # Only the first lanes are walked out: the plan is made again as soon as the map grows.
        return follow_lanes(graph, known, state, nodes, chosen[:self.horizon], self.turn_units)

    def new_plan(self, row: OnlineRow, known: np.ndarray, state: State) -> list[int]:
        return self.lane_tour(known, state) or nearest_path(
            known, state, self.scratch, targets=UNKNOWN_TARGET, turn_units=self.turn_units,
            block_corner_cutting=self.block_corner_cutting)
