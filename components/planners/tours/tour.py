"""Near-optimal tour: an LKH tour over all reachable tiles, followed step by step."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from components.env.constants import CLEAN, DIRTY, TILE_SIZE_M, turn_units
from components.planners.base import GridPlanner, PlannerContext, RowState, State, next_state
from components.planners.greedy import greedy_actions
from components.planners.paths import DIAGONAL_UNITS, METRES_PER_UNIT, STRAIGHT_UNITS, GridGraph
from components.planners.tours.tsp import LKHSettings, TourCache, default_cache_dir, solve_tour


@dataclass(frozen=True)
class TourPlan:
    """The actions of one episode of the tour planner, and how they were found.

    Attributes:
        actions: the whole episode, first action first.
        source: ``"lkh"`` (the solver's tour) or ``"greedy"`` (greedy was shorter).
        distance_m, rotations: of ``actions`` from the start state.
        tour_distance_m, greedy_distance_m: of the followed tour and of greedy's path.
        lower_bound_m: ``(F - 1) * 0.5`` for the F reachable tiles.
        solve_s: solver seconds when it was solved; ``cached``: whether it came from the cache.
        order: the tour's tiles in visiting order (empty when greedy's path won).
    """

    actions: tuple[int, ...]
    source: str
    distance_m: float
    rotations: int
    tour_distance_m: float
    greedy_distance_m: float
    lower_bound_m: float
    solve_s: float
    cached: bool
    order: tuple[tuple[int, int], ...] = ()

    @property
    def gap(self) -> float:
        """How far ``distance_m`` is above the lower bound, as a fraction of it (0 = optimal)."""
        return (self.distance_m - self.lower_bound_m) / self.lower_bound_m if self.lower_bound_m else 0.0

    @property
    def note(self) -> str:
        """One line for the evaluation's report."""
        how = "from the cache" if self.cached else f"solved in {self.solve_s:.2f} s"
        over = 100 * (self.tour_distance_m - self.lower_bound_m) / max(self.lower_bound_m, 1e-9)
        return (f"LKH tour {how}: {self.tour_distance_m:.1f} m, {over:+.1f}% over the lower bound "
                f"{self.lower_bound_m:.1f} m; greedy {self.greedy_distance_m:.1f} m; followed: {self.source}")


def replay(graph: GridGraph, state: State, actions: list[int] | tuple[int, ...]) -> tuple[float, int]:
    """Distance (m) and rotations (45-degree units) of ``actions`` from ``state``."""
    units, turns = 0, 0
    for a in actions:
        turns += turn_units(state[2], a)
        nxt = next_state(graph, state, a)
        if nxt[:2] != state[:2]:
            units += DIAGONAL_UNITS if a % 2 else STRAIGHT_UNITS
        state = nxt
    return units * METRES_PER_UNIT, turns


def follow_order(graph: GridGraph, grid: np.ndarray, state: State, order: tuple[tuple[int, int], ...]) -> list[int]:
    """Actions that visit ``order``'s tiles in turn, skipping tiles already clean on arrival.

    Each leg is the shortest path (fewest turns among them) to the next dirty tile of the
    order; skipping a tile cleaned on the way never lengthens the path (triangle inequality).
    """
    work = np.array(grid, copy=True)
    work[state[0], state[1]] = CLEAN
    actions: list[int] = []
    for tile in order:
        if work[tile] != DIRTY:
            continue
        leg = graph.plan_to(tile, (state[0], state[1]), state[2])
        for a in leg:
            state = next_state(graph, state, a)
            work[state[0], state[1]] = CLEAN
        actions.extend(leg)
    return actions


class TourPlanner(GridPlanner):
    """Follow a near-optimal tour over every reachable tile, from an LKH solve on path lengths.

    At an episode start the planner solves (or takes from its cache) the open tour from the
    start tile, expands it leg by leg into moves, and compares it with greedy
    nearest-dirty's path from the same state: the shorter one (distance, then rotations)
    is followed, so the tour is never worse than greedy; :attr:`plans` says which won and
    how far it is from the lower bound ``(F - 1) * 0.5`` m. Plans are cached per
    ``(layout, start, heading)``. Should the robot leave the plan (another policy acted, as
    when the tour labels a learner's states for DAgger), ``recover`` says how it goes on:
    ``"greedy"`` finishes the room by nearest dirty tile; ``"order"`` heads for the first
    dirty tile of the tour's own order, leg by leg as the tour itself is expanded, so its
    answer off the plan agrees with the plan.

    Args:
        block_corner_cutting: the env's diagonal rule.
        runs, max_trials, initial_period, lkh_seed, row_bias: solver settings (see
            :class:`~components.planners.tours.tsp.LKHSettings`).
        cache_dir: folder of the disk cache of solved tours (default
            :func:`~components.planners.tours.tsp.default_cache_dir`).
        disk_cache: keep solved tours on disk (memory only when False).
        recover: off the plan, ``"greedy"`` or ``"order"`` (above).
    """

    RECOVER = ("greedy", "order")

    def __init__(self, block_corner_cutting: bool = False, runs: int = 1, max_trials: int = 100,
                 initial_period: int = 100, lkh_seed: int = 1, row_bias: int = 100,
                 cache_dir: str | os.PathLike[str] | None = None, disk_cache: bool = True,
                 recover: str = "greedy") -> None:
        super().__init__(block_corner_cutting)
        if recover not in self.RECOVER:
            raise ValueError(f"tour recover: expected one of {list(self.RECOVER)}, got {recover!r}")
        self.recover = recover
        self.settings = LKHSettings(runs, max_trials, initial_period, lkh_seed, row_bias)
        directory = (cache_dir if cache_dir is not None else default_cache_dir()) if disk_cache else None
        self.cache = TourCache(directory)
        #: Plans by ``(layout key, start tile, heading)``.
        self.plans: dict[tuple[bytes, tuple[int, int], int], TourPlan] = {}

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "TourPlanner":
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def plan_episode(self, graph: GridGraph, grid: np.ndarray, state: State, key: bytes = b"") -> TourPlan:
        """The episode plan from ``state`` on ``grid`` (fresh: only the start tile clean)."""
        cache_key = (key or graph.obstacles.tobytes(), (state[0], state[1]), state[2])
        if (plan := self.plans.get(cache_key)) is not None:
            return plan
        solved = solve_tour(graph, (state[0], state[1]), self.settings, self.cache)
        tour = follow_order(graph, grid, state, solved.order)
        greedy = greedy_actions(graph, grid, state)
        tour_m, tour_rot = replay(graph, state, tour)
        greedy_m, greedy_rot = replay(graph, state, greedy)
        use_tour = (round(tour_m, 6), tour_rot) <= (round(greedy_m, 6), greedy_rot)
        plan = TourPlan(tuple(tour if use_tour else greedy), "lkh" if use_tour else "greedy",
                        tour_m if use_tour else greedy_m, tour_rot if use_tour else greedy_rot,
                        tour_m, greedy_m, (len(solved.order) - 1) * TILE_SIZE_M, solved.solve_s, solved.cached,
                        tuple(solved.order) if use_tour else ())
        self.plans[cache_key] = plan
        return plan

    def start_episode(self, row: RowState, grid: np.ndarray, state: State) -> None:
        if (grid == CLEAN).sum() == 1:  # a fresh episode: follow the tour
            row.memo["tour"] = self.plan_episode(row.graph, grid, state, row.key)

    def new_plan(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        plan = row.memo.pop("tour", None)
        if plan is not None:
            row.memo["order"] = plan.order if self.recover == "order" else ()
            if plan.actions:
                return list(plan.actions)
        order, pos = row.memo.get("order", ()), row.memo.get("order_pos", 0)
        # The order's first dirty tile: where the tour's own expansion would go next (a tile
        # once clean stays clean, so the position only moves forward).
        while pos < len(order) and grid[order[pos]] != DIRTY:
            pos += 1
        row.memo["order_pos"] = pos
        if pos == len(order):
            return self.nearest_dirty(row, grid, state)
        return row.graph.plan_to(order[pos], (state[0], state[1]), state[2])
