"""Lane tour: straight lanes ordered by an LKH tour that prices every turn in cleaning time.

The LKH tile tour (:mod:`components.planners.tours.tour`) minimises distance and sees turns only
through a crude bias, so it saves distance and loses it again in rotations. This planner
optimises the cleaning time ``distance / speed + rotations * turn_s`` itself:

1. the reachable tiles are split into straight lanes (:func:`~components.planners.tours.lanes.decompose_lanes`:
   rows first or columns first, both tried);
2. every lane is a cluster of poses: a lane of 2+ tiles is swept in one of its two
   directions, a one-tile lane is entered facing one of the 8 headings; the cost between
   two poses is the cheapest time-priced path from where one lane ends (tile and heading)
   to the start of the next, with the turn into the next lane included;
3. the order and direction of the lanes is a generalised TSP (one pose of each cluster),
   turned into an asymmetric TSP by the Noon-Bean transformation and solved by LKH (exact
   by enumeration for a few lanes), as an open path from the robot's start pose;
4. the lanes are followed in that order, skipping tiles already cleaned on the way, each
   leg again the cheapest time-priced path;
5. the tile order of that path is improved by 2-opt and or-opt on the exact cleaning time
   (:mod:`components.planners.tours.turn_opt`).

:class:`LaneTourPlanner` does this from each of its seed orders (rows first, columns first,
and optionally the LKH tile tour or boustrophedon's sweep) and keeps the plan of least
cleaning time. See ``docs/planners.md``.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from components.env.constants import CLEAN, DIRTY, N_HEADINGS
from components.evaluation.metrics import CleaningTime
from components.planners.sweeps.boustrophedon import BoustrophedonPlanner
from components.planners.base import GridPlanner, PlannerContext, RowState, State, next_state
from components.planners.tours.lanes import (AXIS_DIRECTION, INF, SINGLE, STEP_UNITS, Tile, arrival_add,
                                       cost_matrix_kernel, decompose_lanes, leg_kernel, leg_table_kernel, refollow,
                                       turn_add, turn_cost_units)
from components.planners.paths import GridGraph
from components.planners.tours.tour import replay
from components.planners.tours.tsp import LKHSettings, TourCache, default_cache_dir, solve_tour
from components.planners.tours.turn_opt import improve_order

#: Up to this many lanes the order is found by enumeration (exact).
EXACT_MAX_LANES: int = 5
#: Solver cost units per path length unit (LKH scales costs by 100 internally, in 32 bits).
_SCALE = 100
#: Largest cluster penalty of the Noon-Bean matrix (its forbidden arcs cost 3x this).
_BIG_MAX = 4_000_000


@dataclass(frozen=True)
class LaneNodes:
    """The poses of a lane decomposition, one GTSP node each.

    Attributes:
        lanes: ``(axis, tiles)`` of every lane (see :func:`~components.planners.tours.lanes.decompose_lanes`).
        cluster: int64 ``[N]``, the lane of each node.
        direction: int64 ``[N]``, the sweep direction of a lane node; the arrival heading of
            a one-tile lane's node.
        entry_tile: int64 ``[N]``, the flat tile where the node's lane starts.
        entry_add: int64 ``[N, 8]``, extra cost per arrival heading at ``entry_tile``.
        exit_state: int64 ``[N]``, the ``tile * 8 + heading`` state after the lane.
    """

    lanes: list[tuple[int, tuple[Tile, ...]]]
    cluster: np.ndarray
    direction: np.ndarray
    entry_tile: np.ndarray
    entry_add: np.ndarray
    exit_state: np.ndarray


def lane_nodes(graph: GridGraph, lanes: list[tuple[int, tuple[Tile, ...]]], turn_units: int,
               start_state: int) -> LaneNodes:
    """The GTSP nodes of ``lanes``: two directions a lane, enterable headings a one-tile lane."""
    # One row a node: (lane, direction or arrival heading, entry tile, exit state); add[8] beside.
    rows: list[tuple[int, int, int, int]] = []
    adds: list[np.ndarray] = []
    entered = np.zeros((graph.table.shape[0], N_HEADINGS), dtype=bool)
    for h in range(N_HEADINGS):  # which tile can be entered facing which heading
        targets = graph.table[:, h]
        entered[targets[targets >= 0], h] = True
    for i, (axis, tiles) in enumerate(lanes):
        if axis == SINGLE:
            flat = graph.flat(tiles[0])
            for h in range(N_HEADINGS):  # the start pose counts as entered: the robot is there
                if entered[flat, h] or start_state == flat * N_HEADINGS + h:
                    rows.append((i, h, flat, flat * N_HEADINGS + h))
                    adds.append(arrival_add(h))
            continue
        for d, seq in ((AXIS_DIRECTION[axis], tiles), ((AXIS_DIRECTION[axis] + 4) % N_HEADINGS, tiles[::-1])):
            rows.append((i, d, graph.flat(seq[0]), graph.flat(seq[-1]) * N_HEADINGS + d))
            adds.append(turn_add(d, turn_units))
    table = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    return LaneNodes(lanes, *(np.ascontiguousarray(table[:, k]) for k in range(3)),
                     np.asarray(adds, dtype=np.int64).reshape(-1, N_HEADINGS), np.ascontiguousarray(table[:, 3]))


def _viterbi(start: np.ndarray, cost: np.ndarray, groups: list[np.ndarray]) -> tuple[int, list[int]]:
    """The cheapest choice of one node a group, groups in the given order: (cost, nodes)."""
    best = {int(n): (int(start[n]), [int(n)]) for n in groups[0]}
    for group in groups[1:]:
        best = {int(n): min((c + int(cost[p, n]), path + [int(n)]) for p, (c, path) in best.items())
                for n in group}
    return min(best.values())


def _exact_order(start: np.ndarray, cost: np.ndarray, cluster: np.ndarray) -> list[int]:
    k = int(cluster.max()) + 1
    groups = [np.flatnonzero(cluster == c) for c in range(k)]
    return min(_viterbi(start, cost, [groups[c] for c in p]) for p in itertools.permutations(range(k)))[1]


def _noon_bean(start: np.ndarray, cost: np.ndarray, cluster: np.ndarray) -> np.ndarray:
    """The ATSP matrix (dummy start node last) whose tours are the GTSP's open paths."""
    n = cost.shape[0]
    succ = np.empty(n, dtype=np.int64)  # the next node of the cluster's zero cycle
    for c in np.unique(cluster):
        members = np.flatnonzero(cluster == c)
        succ[members] = np.roll(members, -1)
    # Every tour pays ``big`` once a cluster when it visits each cluster's nodes in one run;
    # splitting a run would pay it again. Capped so LKH's 32-bit costs (x100 inside) cannot
    # overflow; the decoding below is valid for any tour anyway.
    big = min(int(max(cost.max(), start.max(), 1)) * (int(cluster.max()) + 2) + 1, _BIG_MAX)
    forbid = 3 * big
    m = np.full((n + 1, n + 1), forbid, dtype=np.int64)
    # Leaving a cluster from node u costs what leaving from its cycle successor would: the
    # tour enters a cluster at its chosen node, walks the zero cycle and leaves from the
    # node before it, so the chosen (entry) node's outgoing cost is the one paid.
    inter = cluster[:, None] != cluster[None, :]
    m[:n, :n] = np.where(inter, cost[succ] + big, forbid)
    m[np.arange(n), succ] = np.where(succ != np.arange(n), 0, forbid)
    m[n, :n] = start + big
    m[:n, n] = big
    return m


def _lkh_atsp(matrix: np.ndarray, settings: LKHSettings) -> list[int]:
    n = matrix.shape[0]
    problem = (f"TYPE : ATSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EXPLICIT\nEDGE_WEIGHT_FORMAT : FULL_MATRIX\n"
               "EDGE_WEIGHT_SECTION\n" + "\n".join(" ".join(map(str, r)) for r in matrix.tolist()) + "\nEOF\n")
    from elkai import _elkai  # LKH-3 with every parameter (see tsp._lkh_closed_tour)
    return [int(i) - 1 for i in _elkai.solve_problem(settings.parameters(), problem)]


def solve_gtsp(start: np.ndarray, cost: np.ndarray, cluster: np.ndarray,
               settings: LKHSettings | None = None) -> list[int]:
    """One node of each cluster, in visiting order, for a short open path from the start.

    Args:
        start: int64 ``[N]``, the cost from the start to each node.
        cost: int64 ``[N, N]``, the cost from node to node (asymmetric; same-cluster entries unused).
        cluster: int64 ``[N]``, clusters numbered ``0..K-1``, each non-empty.
        settings: LKH settings (runs, trials, seed; the row bias is not used).

    Returns:
        ``K`` node indices; exact when ``K <=`` :data:`EXACT_MAX_LANES`.

    Raises:
        ValueError: arrays of mismatched shapes, negative costs or clusters not ``0..K-1``.
    """
    start, cost, cluster = (np.asarray(x, dtype=np.int64) for x in (start, cost, cluster))
    n = start.shape[0]
    if start.ndim != 1 or cost.shape != (n, n) or cluster.shape != (n,) or n == 0:
        raise ValueError(f"expected start [N], cost [N, N], cluster [N], got {start.shape}, {cost.shape}, "
                         f"{cluster.shape}")
    if (start < 0).any() or (cost < 0).any():
        raise ValueError("expected non-negative costs, got a negative one")
    k = int(cluster.max()) + 1
    if sorted(set(cluster.tolist())) != list(range(k)):
        raise ValueError(f"cluster: expected every cluster of 0..{k - 1} used, got {sorted(set(cluster.tolist()))}")
    if k <= EXACT_MAX_LANES:
        return _exact_order(start, cost, cluster)
    matrix = _noon_bean(start, cost, cluster)
    tour = _lkh_atsp(matrix, settings or LKHSettings())
    d = tour.index(n)
    chosen, seen, last = [], set(), -1
    for node in tour[d + 1:] + tour[:d]:  # the first node entered in each cluster is its choice
        c = int(cluster[node])
        if c != last and c not in seen:
            chosen.append(node)
            seen.add(c)
        last = c
    return chosen


def plan_cost(start: np.ndarray, cost: np.ndarray, nodes: list[int]) -> int:
    """The cost of visiting ``nodes`` in order from the start."""
    return int(start[nodes[0]] + sum(int(cost[a, b]) for a, b in zip(nodes, nodes[1:])))


def order_lanes(graph: GridGraph, lanes: list[tuple[int, tuple[Tile, ...]]], start_state: int, turn_units: int,
                settings: LKHSettings | None = None) -> tuple[LaneNodes, list[int]]:
    """The GTSP nodes of ``lanes`` and the chosen nodes in sweep order (costs in solver units)."""
    nodes = lane_nodes(graph, lanes, turn_units, start_state)
    sources = np.concatenate([[start_state], nodes.exit_state]).astype(np.int64)
    full = cost_matrix_kernel(graph.table, STEP_UNITS, np.int64(turn_units), sources, nodes.entry_tile,
                              nodes.entry_add)
    if (full >= INF).any():  # pragma: no cover - lanes are of reachable tiles
        full = np.where(full >= INF, full[full < INF].max() * 10, full)
    scaled = (full + _SCALE // 2) // _SCALE
    return nodes, solve_gtsp(scaled[0], scaled[1:], nodes.cluster, settings)


def _lane_targets(work: np.ndarray, nodes: LaneNodes, node: int) -> tuple[list[Tile], int]:
    """The dirty span of ``node``'s lane in sweep order, and the lane direction (-1 for one tile)."""
    axis, tiles = nodes.lanes[int(nodes.cluster[node])]
    if axis == SINGLE:
        return ([tiles[0]] if work[tiles[0]] == DIRTY else []), -1
    d = int(nodes.direction[node])
    seq = tiles if d == AXIS_DIRECTION[axis] else tiles[::-1]
    dirty = [i for i, t in enumerate(seq) if work[t] == DIRTY]
    return (list(seq[dirty[0]:dirty[-1] + 1]) if dirty else []), d


def follow_lanes(graph: GridGraph, grid: np.ndarray, state: tuple[int, int, int], nodes: LaneNodes,
                 chosen: list[int], turn_units: int) -> list[int]:
    """Actions that sweep the chosen lane poses in order, skipping tiles already clean.

    A lane's dirty span is reached by the cheapest time-priced path (facing along the lane
    priced in) and then swept straight; a one-tile lane is reached by the cheapest path.
    """
    work = np.array(grid, copy=True)
    work[state[0], state[1]] = CLEAN
    s = graph.flat(state[:2]) * N_HEADINGS + state[2]
    actions: list[int] = []
    for node in chosen:
        span, d = _lane_targets(work, nodes, node)
        if not span:
            continue
        add = turn_add(d, turn_units) if d >= 0 and len(span) > 1 else np.zeros(N_HEADINGS, dtype=np.int64)
        leg = [int(a) for a in leg_kernel(graph.table, STEP_UNITS, np.int64(turn_units), np.int64(s),
                                          np.int64(graph.flat(span[0])), add)]
        leg += [d] * (len(span) - 1)
        for a in leg:
            nxt = graph.step(s // N_HEADINGS, a)
            if nxt < 0:  # pragma: no cover - paths and lanes only use free moves
                raise RuntimeError(f"lane tour: blocked move {a} from tile {graph.tile(s // N_HEADINGS)}")
            s = nxt * N_HEADINGS + a
            work[graph.tile(nxt)] = CLEAN
        actions.extend(leg)
    return actions


def first_visits(graph: GridGraph, state: State, actions: list[int], index: dict[int, int]) -> np.ndarray:
    """The order (indices of ``index``) in which ``actions`` from ``state`` first reach each tile."""
    order = [index[graph.flat(state[:2])]]
    seen = set(order)
    for a in actions:
        state = next_state(graph, state, a)
        k = index[graph.flat(state[:2])]
        if k not in seen:
            seen.add(k)
            order.append(k)
    return np.asarray(order, dtype=np.int64)


@dataclass(frozen=True)
class LanePlan:
    """The actions of one episode of the lane tour, and how they were found.

    Attributes:
        actions: the whole episode, first action first.
        seed: the order that was improved into it: ``"rows"``, ``"columns"`` (lane tours,
            rows or columns first) or ``"tour"`` (the LKH tile tour).
        distance_m, rotations, seconds: of ``actions`` from the start state (``seconds`` at
            the planner's speed and turn time).
        solve_s: seconds spent planning (every seed order tried).
    """

    actions: tuple[int, ...]
    seed: str
    distance_m: float
    rotations: int
    seconds: float
    solve_s: float

    @property
    def note(self) -> str:
        """One line for the evaluation's report."""
        return (f"lane tour from the {self.seed!r} order, planned in {self.solve_s:.2f} s: {self.distance_m:.1f} m, "
                f"{self.rotations} rotations, {self.seconds:.1f} s of cleaning time")


class LaneTourPlanner(GridPlanner):
    """Sweep the room in straight lanes, then improve the order on the exact cleaning time.

    At an episode start the planner makes a tile order from each of its ``seeds``: a lane
    tour with rows first, one with columns first (see the module docstring) or the LKH tile
    tour (:func:`~components.planners.tours.tsp.solve_tour`, row bias ``tour_row_bias``); improves
    each by 2-opt and or-opt on the exact cleaning time of the followed path
    (:func:`~components.planners.tours.turn_opt.improve_order`, unless ``improve`` is False),
    and follows the one of least ``distance / speed_mps + rotations * turn_s``. Plans are
    kept in memory per ``(layout, start, heading)``; should the robot leave the plan, it
    finishes the room greedily from where it is.

    Args:
        block_corner_cutting: the env's diagonal rule.
        seeds: the orders to start from: ``"rows"``, ``"columns"``, ``"tour"``.
        speed_mps, turn_s: the cleaning time's speed and seconds per 45-degree turn (the
            evaluation's ``eval.speed_mps`` and ``eval.turn_s``).
        improve: run the local search (False: follow the seed orders as they are).
        max_run: the longest run of tiles or-opt moves (0: 2-opt only).
        n_near: candidate legs a tile of the local search (see ``improve_order``).
        kicks: rounds of iterated local search after the first local optimum.
        runs, max_trials, initial_period, lkh_seed: LKH settings (see
            :class:`~components.planners.tours.tsp.LKHSettings`) of the lane and tile tours.
        tour_row_bias: the tile tour's row bias (seed ``"tour"`` only).

    Raises:
        ValueError: unknown or no ``seeds``, or a bad speed, turn time or LKH setting.
    """

    SEEDS = ("rows", "columns", "tour", "boustrophedon")

    def __init__(self, block_corner_cutting: bool = False, seeds: Sequence[str] = ("rows", "columns"),
                 speed_mps: float = 0.3, turn_s: float = 0.5, improve: bool = True, max_run: int = 3, n_near: int = 10,
                 kicks: int = 100,
                 runs: int = 1, max_trials: int = 100, initial_period: int = 100, lkh_seed: int = 1,
                 tour_row_bias: int = 2000) -> None:
        super().__init__(block_corner_cutting)
        self.seeds = list(seeds)
        if not self.seeds or any(s not in self.SEEDS for s in self.seeds):
            raise ValueError(f"seeds: expected a non-empty list of {list(self.SEEDS)}, got {self.seeds!r}")
        for key, value, low in (("max_run", max_run, 0), ("n_near", n_near, 1), ("kicks", kicks, 0)):
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{key}: expected an integer >= {low}, got {value!r}")
        self.turn_units = turn_cost_units(speed_mps, turn_s)
        self.cleaning_time = CleaningTime(float(speed_mps), float(turn_s))
        self.improve, self.max_run, self.n_near, self.kicks = bool(improve), max_run, n_near, kicks
        self.settings = LKHSettings(runs, max_trials, initial_period, lkh_seed, 0)
        self.tour_settings = LKHSettings(runs, max_trials, initial_period, lkh_seed, tour_row_bias)
        self.tour_cache = TourCache(default_cache_dir())
        self.sweeper = BoustrophedonPlanner(block_corner_cutting)
        #: Plans by ``(layout key, start tile, heading)``.
        self.plans: dict[tuple[bytes, tuple[int, int], int], LanePlan] = {}

    @classmethod
    def from_context(cls, ctx: PlannerContext, **params: Any) -> "LaneTourPlanner":
        return cls(block_corner_cutting=ctx.block_corner_cutting, **params)

    def _seed_order(self, graph: GridGraph, grid: np.ndarray, state: State, seed: str,
                    index: dict[int, int]) -> np.ndarray:
        """The tile order (indices of ``index``) of one seed, the start tile first."""
        if seed == "tour":
            solved = solve_tour(graph, state[:2], self.tour_settings, self.tour_cache)
            return np.asarray([index[graph.flat(t)] for t in solved.order], dtype=np.int64)
        if seed == "boustrophedon":
            return first_visits(graph, state, list(self.sweeper.plan_coverage(graph, grid, state).actions), index)
        free = np.zeros(graph.shape, dtype=bool)
        free.reshape(-1)[list(index)] = True
        start_state = graph.flat(state[:2]) * N_HEADINGS + state[2]
        nodes, chosen = order_lanes(graph, decompose_lanes(free, self.SEEDS.index(seed)), start_state,
                                    self.turn_units, self.settings)
        return first_visits(graph, state, follow_lanes(graph, grid, state, nodes, chosen, self.turn_units), index)

    def plan_episode(self, graph: GridGraph, grid: np.ndarray, state: State, key: bytes = b"") -> LanePlan:
        """The episode plan from ``state`` on ``grid`` (fresh: only the start tile clean)."""
        cache_key = (key or graph.obstacles.tobytes(), (state[0], state[1]), state[2])
        if (plan := self.plans.get(cache_key)) is not None:
            return plan
        t0 = time.perf_counter()
        tiles = graph.reachable_from(state[:2])
        index = {int(t): k for k, t in enumerate(tiles)}
        legs = leg_table_kernel(graph.table, STEP_UNITS, np.int64(self.turn_units), tiles)
        best: tuple[float, str, list[int], float, int] | None = None
        for seed in self.seeds:
            order = self._seed_order(graph, grid, state, seed, index)
            if not self.improve:  # the seed order as it is, each leg fitted to its ends
                actions = refollow(graph, grid, state, tiles, order, legs[1], self.turn_units)
                metres, turns = replay(graph, state, actions)
                best = min(best or (np.inf, seed, [], 0.0, 0), (self.cleaning_time.seconds(metres, turns), seed, actions,
                                                                metres, turns), key=lambda b: b[0])
                continue
            order, actions = improve_order(graph, tiles, order, state[2], self.turn_units, self.max_run,
                                           self.n_near, self.kicks, self.settings.seed, legs=legs)
            for acts in (actions, refollow(graph, grid, state, tiles, order, legs[1], self.turn_units)):
                metres, turns = replay(graph, state, acts)
                seconds = self.cleaning_time.seconds(metres, turns)
                if best is None or seconds < best[0] - 1e-9:
                    best = (seconds, seed, acts, metres, turns)
        seconds, seed, actions, metres, turns = best
        plan = LanePlan(tuple(actions), seed, metres, turns, seconds, time.perf_counter() - t0)
        self.plans[cache_key] = plan
        return plan

    def start_episode(self, row: RowState, grid: np.ndarray, state: State) -> None:
        if (grid == CLEAN).sum() == 1:  # a fresh episode: follow the plan
            row.memo["lanes"] = self.plan_episode(row.graph, grid, state, row.key)

    def new_plan(self, row: RowState, grid: np.ndarray, state: State) -> list[int]:
        plan = row.memo.pop("lanes", None)
        if plan is not None and plan.actions:
            return list(plan.actions)
        return self.nearest_dirty(row, grid, state)
