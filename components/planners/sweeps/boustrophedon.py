"""Boustrophedon cellular decomposition: split the room into cells, tour them, sweep each.

What ipa_coverage_planning and most commercial cleaning robots do: the free tiles are
split into cells by a sweep line (:mod:`components.planners.sweeps.decomposition`), the cells
are ordered, each with its best start corner, by a small tour
(:mod:`components.planners.sweeps.cell_tour`), and every cell is swept with back-and-forth
lanes; the robot travels between lanes and cells by shortest paths.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from components.env.constants import CLEAN, DIRTY, TILE_SIZE_M
from components.planners.base import GridPlanner, PlannerContext, RowState, State
from components.planners.sweeps.cell_tour import order_cells
from components.planners.sweeps.decomposition import Cell, Tile, decompose
from components.planners.paths import DIAGONAL_UNITS, METRES_PER_UNIT, STRAIGHT_UNITS, GridGraph
from components.planners.tours.tour import follow_order, replay

#: Sweep directions by name: lanes along columns (a column sweep) or along rows.
AXES: dict[str, int] = {"columns": 1, "rows": 0}


@dataclass(frozen=True)
class SweepPlan:
    """The coverage of one episode (or of what is left of it) by the boustrophedon planner.

    Attributes:
        actions: every action, first first.
        axis: the decomposition's sweep line: 1 along columns; 0 along rows.
        cells: the cells in sweep order, each with its variant (see :func:`sweep_of`: the
            start corner, and 4..7 for lanes turned 90 degrees).
        distance_m, rotations: of ``actions`` from the start state.
        lower_bound_m: ``(F - 1) * 0.5`` for the F tiles to cover (the robot's included).
    """

    actions: tuple[int, ...]
    axis: int
    cells: tuple[tuple[Cell, int], ...]
    distance_m: float
    rotations: int
    lower_bound_m: float

    @property
    def note(self) -> str:
        """One line for the evaluation's report."""
        gap = 100 * (self.distance_m - self.lower_bound_m) / max(self.lower_bound_m, 1e-9)
        line = "columns" if self.axis == 1 else "rows"
        turned = sum(v >= 4 for _, v in self.cells)
        return (f"{len(self.cells)} cells from a sweep along {line} ({turned} with lanes turned): "
                f"{self.distance_m:.1f} m, {gap:+.1f}% over the lower bound {self.lower_bound_m:.1f} m, "
                f"{self.rotations} rotations")


def _octile(a: Tile, b: Tile) -> int:
    """Length of the straight-and-diagonal way from ``a`` to ``b`` ignoring obstacles."""
    dr, dc = abs(a[0] - b[0]), abs(a[1] - b[1])
    return min(dr, dc) * DIAGONAL_UNITS + abs(dr - dc) * STRAIGHT_UNITS


def _sweep_length(tiles: list[Tile]) -> int:
    return sum(_octile(a, b) for a, b in zip(tiles, tiles[1:]))


#: Ways to sweep a cell: 4 corners with its own lanes, then 4 with lanes turned 90 degrees.
VARIANTS = 8
#: Node cost of a variant that does not exist (a cell that is not one cell crosswise).
_RULED_OUT = 10**12
#: Turns of a lane change, in 45-degree units (two quarter turns).
_LANE_CHANGE_UNITS = 4


def sweep_of(cell: Cell, variant: int) -> list[Tile] | None:
    """The tiles of ``cell`` in sweep order for ``variant`` (0..7), or ``None`` when it does not exist."""
    form = cell if variant < 4 else cell.crosswise()
    return None if form is None else form.sweep(variant % 4)


def cell_costs(graph: GridGraph, cells: list[Cell], start: Tile,
               turn_units: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``start_cost``, ``cost``, ``node_cost`` of :func:`order_cells` with :data:`VARIANTS` a cell.

    Node ``8 * cell + variant`` enters the cell at its sweep's first tile and leaves at its
    last; travel costs are shortest path lengths; a sweep costs the sum of its
    tile-to-tile steps plus ``turn_units`` for each 45-degree unit of its lane changes.
    """
    sweeps = [sweep_of(cell, v) for cell in cells for v in range(VARIANTS)]
    real = [s if s is not None else [start] for s in sweeps]
    ends = sorted({start, *(s[0] for s in real), *(s[-1] for s in real)})
    index = {t: i for i, t in enumerate(ends)}
    dist = graph.pair_distances(np.array([graph.flat(t) for t in ends], dtype=np.int64))
    entry = np.array([index[s[0]] for s in real], dtype=np.int64)
    exit_ = np.array([index[s[-1]] for s in real], dtype=np.int64)
    node_cost = np.array([_RULED_OUT if s is None else _sweep_length(s) + turn_units * _lane_turns(s)
                          for s in sweeps], dtype=np.int64)
    return dist[index[start], entry], dist[np.ix_(exit_, entry)], node_cost


def _lane_turns(tiles: list[Tile]) -> int:
    """45-degree units of a sweep's lane changes (steps that leave the lane's line)."""
    axis_changes = sum(1 for a, b, c in zip(tiles, tiles[1:], tiles[2:])
                       if (b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1]))
    return axis_changes * _LANE_CHANGE_UNITS // 2


def sweep_order(graph: GridGraph, grid: np.ndarray, state: State, axis: int, turn_units: int = 0,
                crosswise: bool = True) -> tuple[list[Tile], list[tuple[Cell, int]]]:
    """The tiles to visit, in order, to cover the reachable dirty tiles with cells along ``axis``.

    The robot's own tile is part of the decomposition (so a fresh room is split whole).
    """
    tile = (state[0], state[1])
    reach = np.zeros(graph.shape[0] * graph.shape[1], dtype=bool)
    reach[graph.reachable_from(tile)] = True
    mask = reach.reshape(graph.shape) & (np.asarray(grid) == DIRTY)
    mask[tile] = True
    cells = decompose(mask, axis)
    start_cost, cost, node_cost = cell_costs(graph, cells, tile, turn_units)
    if not crosswise:
        node_cost.reshape(-1, VARIANTS)[:, 4:] = _RULED_OUT
    order = [(cells[c], v) for c, v in order_cells(start_cost, cost, node_cost, VARIANTS)]
    return [t for cell, v in order for t in sweep_of(cell, v) or []], order


class BoustrophedonPlanner(GridPlanner):
    """Sweep the cells of a boustrophedon decomposition in a short tour, lane by lane.

    At an episode start the planner decomposes the reachable tiles along each sweep
    direction of ``axes``, orders the cells and the way each is swept (start corner; lanes
    along the sweep line or, with ``crosswise``, turned 90 degrees where the cell allows)
    by the cheapest open path (:func:`~components.planners.sweeps.cell_tour.order_cells`: path
    length plus ``turn_weight`` per 45-degree unit of lane changes), expands the order into
    moves (shortest paths between lanes and cells, skipping tiles already cleaned on the
    way) and keeps the direction whose path is cheapest (metres plus ``turn_weight`` per
    45-degree unit; 0: the shortest, rotations breaking ties). Plans of fresh rooms are
    cached per ``(layout, start, heading)`` in :attr:`plans`.

    Closed loop: should the robot be anywhere but where the plan expects it, the planner
    plans anew from there over the tiles still dirty; once a plan is followed to its end
    anything left is finished greedily by the nearest dirty tile.

    Args:
        block_corner_cutting: the env's diagonal rule.
        axes: the sweep directions to try, ``"columns"`` and/or ``"rows"``.
        crosswise: let a cell be swept with its lanes turned 90 degrees.
        turn_weight: metres a 45-degree turn unit is worth when plans are compared (>= 0).
    """

    def __init__(self, block_corner_cutting: bool = False, axes: str | Sequence[str] = ("columns", "rows"),
                 crosswise: bool = True, turn_weight: float = 0.05) -> None:
        super().__init__(block_corner_cutting)
        if isinstance(turn_weight, bool) or not isinstance(turn_weight, (int, float)) or not turn_weight >= 0:
            raise ValueError(f"turn_weight: expected a number >= 0 (metres per 45-degree turn), got {turn_weight!r}")
        self.turn_weight = float(turn_weight)
        self.crosswise = bool(crosswise)
        names = (axes,) if isinstance(axes, str) or not isinstance(axes, Iterable) else tuple(axes)
        if not names or any(not isinstance(a, str) or a not in AXES for a in names):
            raise ValueError(f"axes: expected a non-empty list of {sorted(AXES)}, got {axes!r}")
        self.axes = tuple(AXES[a] for a in dict.fromkeys(names))
        #: Plans of fresh rooms by ``(layout key, start tile, heading)``.
        self.plans: dict[tuple[bytes, Tile, int], SweepPlan] = {}

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "BoustrophedonPlanner":
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def plan_coverage(self, graph: GridGraph, grid: np.ndarray, state: State) -> SweepPlan:
        """The shortest of the sweep directions' plans from ``state`` over ``grid``'s dirty tiles."""
        plans = []
        for axis in self.axes:
            tiles, cells = sweep_order(graph, grid, state, axis, round(self.turn_weight / METRES_PER_UNIT),
                                       self.crosswise)
            actions = follow_order(graph, grid, state, tuple(tiles))
            metres, rotations = replay(graph, state, actions)
            plans.append(SweepPlan(tuple(actions), axis, tuple(cells), metres, rotations,
                                   (len(tiles) - 1) * TILE_SIZE_M))
        return min(plans, key=lambda p: (round(p.distance_m + self.turn_weight * p.rotations, 6), p.rotations))

    def _plan_for(self, row: RowState, grid: np.ndarray, state: State) -> SweepPlan:
        fresh = grid[state[0], state[1]] == CLEAN and int((grid == CLEAN).sum()) == 1
        if not fresh:
            return self.plan_coverage(row.graph, grid, state)
        key = (row.key, (state[0], state[1]), state[2])
        if (plan := self.plans.get(key)) is None:
            plan = self.plans[key] = self.plan_coverage(row.graph, grid, state)
        return plan

    def new_plan(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        if row.expect == state:  # a plan followed to its end: finish leftovers greedily
            return self.nearest_dirty(row, grid, state)
        actions = list(self._plan_for(row, grid, state).actions)
        return actions or self.nearest_dirty(row, grid, state)
