"""Open TSP paths over a room's tiles with LKH (via ``elkai``), and a cache of solved tours.

The near-optimal tour visits every reachable tile once in the order that makes the sum
of path lengths between consecutive tiles smallest, starting at the robot's start tile
and ending anywhere. LKH solves closed tours, so the open path is the standard reduction:
a dummy node at distance 0 from the start and at a constant ``C`` (more than any path
length) from every other tile; the best closed tour then enters the dummy from the start
and leaves it to the path's free end, and cutting the dummy out leaves the open path.

LKH sees only lengths, and a grid room has very many tours of (nearly) the same length,
some with twice the turns of others. The solver's matrix therefore adds ``row_bias``
(1 % of a tile by default) to every move that is not east-west: among equally long
tours it prefers long straight rows, which roughly halves the rotations at no cost in
distance on the built-in rooms (followed distances are always the true ones).

Solved orders are cached in memory and as JSON files (one a problem, named by a hash of
the obstacle layout, the start tile, the diagonal rule and the solver settings) in
:func:`default_cache_dir`, so repeated evaluations do not solve again.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from components.planners.paths import DIAGONAL_UNITS, STRAIGHT_UNITS, GridGraph

logger = logging.getLogger(__name__)

TOUR_FORMAT = "cleaning-robot-tour/1"
#: Environment variable that overrides the default cache folder.
CACHE_ENV = "CLEANING_ROBOTS_CACHE"
_BRUTE_FORCE_MAX = 7


@dataclass(frozen=True)
class LKHSettings:
    """LKH parameters (see the LKH-2 user guide) and the row bias of the solver's matrix.

    Attributes:
        runs: independent runs (``RUNS``); the best is kept.
        max_trials: trials per run (``MAX_TRIALS``; LKH's default is the node count).
        initial_period: length of the subgradient ascent (``INITIAL_PERIOD``); LKH's default
            (half the node count) spends most of the time there on large rooms.
        seed: LKH's random seed (``SEED``): the same problem gives the same tour (no time
            limit is set, so tours do not depend on the machine's speed).
        row_bias: length units (10000 a tile) added to each move that is not east-west in
            the solver's matrix; 0 for plain lengths.
    """

    runs: int = 1
    max_trials: int = 100
    initial_period: int = 100
    seed: int = 1
    row_bias: int = 100

    def __post_init__(self) -> None:
        for key, value in asdict(self).items():
            low = 0 if key == "row_bias" else 1
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"LKH {key}: expected an integer >= {low}, got {value!r}")

    def step_units(self) -> np.ndarray:
        """The solver's move lengths by action (east and west unbiased)."""
        return np.array([STRAIGHT_UNITS if a in (0, 4) else
                         (DIAGONAL_UNITS if a % 2 else STRAIGHT_UNITS) + self.row_bias
                         for a in range(8)], dtype=np.int64)

    def parameters(self) -> str:
        """The LKH parameter file text."""
        return (f"PROBLEM_FILE = :stdin:\nRUNS = {self.runs}\nMAX_TRIALS = {self.max_trials}\n"
                f"INITIAL_PERIOD = {self.initial_period}\nSEED = {self.seed}\n")


def _path_length(dist: np.ndarray, order: list[int]) -> int:
    return int(sum(dist[a, b] for a, b in zip(order, order[1:])))


def _brute_force(dist: np.ndarray, start: int) -> list[int]:
    rest = [i for i in range(dist.shape[0]) if i != start]
    best = min(itertools.permutations(rest), key=lambda p: _path_length(dist, [start, *p]), default=())
    return [start, *best]


def _lkh_closed_tour(matrix: np.ndarray, settings: LKHSettings) -> list[int]:
    """A closed tour of a symmetric integer matrix, as 0-based node indices (each once)."""
    n = matrix.shape[0]
    problem = (f"TYPE : TSP\nDIMENSION : {n}\nEDGE_WEIGHT_TYPE : EXPLICIT\n"
               f"EDGE_WEIGHT_FORMAT : FULL_MATRIX\nEDGE_WEIGHT_SECTION\n"
               + "\n".join(" ".join(map(str, r)) for r in matrix.tolist()) + "\nEOF\n")
    try:
        from elkai import _elkai  # the solver elkai's DistanceMatrix wraps; takes every LKH parameter
    except ImportError:  # pragma: no cover - another elkai layout: its public API (RUNS only)
        import elkai
        return elkai.DistanceMatrix(matrix.tolist()).solve_tsp(runs=settings.runs)[:-1]
    return [int(i) - 1 for i in _elkai.solve_problem(settings.parameters(), problem)]


def solve_open_path(dist: np.ndarray, start: int, settings: LKHSettings | None = None) -> list[int]:
    """The order of nodes of a short open path that starts at ``start`` and visits all nodes.

    Args:
        dist: symmetric non-negative integer matrix ``[F, F]``.
        start: the first node.
        settings: LKH settings (default :class:`LKHSettings`).

    Returns:
        A permutation of ``range(F)`` beginning with ``start`` (exact for F <= 7).

    Raises:
        ValueError: a non-square or negative matrix, or ``start`` out of range.
    """
    dist = np.asarray(dist, dtype=np.int64)
    f = dist.shape[0] if dist.ndim == 2 else -1
    if dist.ndim != 2 or dist.shape != (f, f) or f < 1 or (dist < 0).any():
        raise ValueError(f"dist: expected a square non-negative matrix, got shape {dist.shape}")
    if not 0 <= start < f:
        raise ValueError(f"start: expected a node in 0..{f - 1}, got {start}")
    if f <= _BRUTE_FORCE_MAX:
        return _brute_force(dist, start)
    big = 2 * int(dist.max()) + 1
    matrix = np.full((f + 1, f + 1), big, dtype=np.int64)
    matrix[:f, :f] = dist
    matrix[f, f] = 0
    matrix[f, start] = matrix[start, f] = 0
    tour = _lkh_closed_tour(matrix, settings or LKHSettings())
    k = tour.index(f)
    order = tour[k + 1:] + tour[:k]
    if order[0] != start:
        order.reverse()
    if order[0] != start or sorted(order) != list(range(f)):  # pragma: no cover - solver contract
        raise RuntimeError(f"LKH returned a tour that is not an open path from node {start}")
    return order


def default_cache_dir() -> Path:
    """``$CLEANING_ROBOTS_CACHE/tours`` when set, else ``~/.cache/cleaning-robots/tours``."""
    root = os.environ.get(CACHE_ENV)
    return Path(root) / "tours" if root else Path.home() / ".cache" / "cleaning-robots" / "tours"


def tour_key(graph: GridGraph, start: tuple[int, int], settings: LKHSettings) -> str:
    """A hash naming the problem: layout, start, diagonal rule, solver settings."""
    h = hashlib.sha256()
    h.update(f"{TOUR_FORMAT}|{graph.shape}|{tuple(start)}|{graph.block_corner_cutting}|{asdict(settings)}|"
             .encode())
    h.update(np.packbits(graph.obstacles).tobytes())
    return h.hexdigest()[:32]


@dataclass(frozen=True)
class SolvedTour:
    """An open tour over a room's reachable tiles.

    Attributes:
        order: ``(row, col)`` tiles, start first, each reachable tile once.
        cost: the solver's cost of the order (biased path lengths, see ``LKHSettings``).
        solve_s: seconds the solver took (path table included) when it was solved.
        cached: whether this came from the cache.
    """

    order: tuple[tuple[int, int], ...]
    cost: int
    solve_s: float
    cached: bool = False


class TourCache:
    """Solved tours in memory and, unless ``directory`` is ``None``, as JSON files there."""

    def __init__(self, directory: str | os.PathLike[str] | None) -> None:
        self.directory = None if directory is None else Path(directory).expanduser()
        self._memory: dict[str, SolvedTour] = {}

    def get(self, key: str, tiles: set[tuple[int, int]]) -> SolvedTour | None:
        """The cached tour of ``key`` if it visits exactly ``tiles``; else ``None``."""
        tour = self._memory.get(key)
        if tour is None and self.directory is not None:
            tour = self._read(self.directory / f"{key}.json")
        if tour is None or set(tour.order) != tiles or len(tour.order) != len(tiles):
            return None
        self._memory[key] = tour
        return SolvedTour(tour.order, tour.cost, tour.solve_s, cached=True)

    def put(self, key: str, tour: SolvedTour) -> None:
        """Remember ``tour`` (and write it to disk, atomically; write errors are logged)."""
        self._memory[key] = tour
        if self.directory is None:
            return
        doc = {"format": TOUR_FORMAT, "key": key, "order": [list(t) for t in tour.order],
               "cost": tour.cost, "solve_s": tour.solve_s}
        path = self.directory / f"{key}.json"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps(doc), encoding="utf-8")
            os.replace(tmp, path)
        except OSError as err:
            logger.warning("tour cache: could not write %s (%s); continuing without it", path, err)

    @staticmethod
    def _read(path: Path) -> SolvedTour | None:
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            if doc.get("format") != TOUR_FORMAT:
                return None
            order = tuple((int(r), int(c)) for r, c in doc["order"])
            return SolvedTour(order, int(doc["cost"]), float(doc["solve_s"]))
        except (OSError, ValueError, KeyError, TypeError):
            return None


def solve_tour(graph: GridGraph, start: tuple[int, int], settings: LKHSettings | None = None,
               cache: TourCache | None = None) -> SolvedTour:
    """The near-optimal open tour over every tile reachable from ``start`` (cached).

    Args:
        graph: the room's graph.
        start: ``(row, col)`` of the start tile (free).
        settings: LKH settings.
        cache: where solved tours are kept (none: always solve).
    """
    settings = settings or LKHSettings()
    t0 = time.perf_counter()
    tiles = graph.reachable_from(start)
    tile_set = {graph.tile(t) for t in tiles.tolist()}
    key = tour_key(graph, start, settings)
    if cache is not None and (hit := cache.get(key, tile_set)) is not None:
        return hit
    src = graph.flat(start)
    dist = graph.pair_distances(tiles, settings.step_units())
    s = int(np.flatnonzero(tiles == src)[0])
    order = solve_open_path(dist, s, settings)
    tour = SolvedTour(tuple(graph.tile(int(tiles[i])) for i in order), _path_length(dist, order),
                      time.perf_counter() - t0)
    logger.info("tour: %d tiles solved in %.2f s", len(order), tour.solve_s)
    if cache is not None:
        cache.put(key, tour)
    return tour
