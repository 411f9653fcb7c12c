"""The range sensor's geometry: its rays, and which tiles must be free for each tile to be seen.

The sensor casts a ray, a straight segment from the centre of the robot's tile, to the
centre of every tile of its footprint. Like a lidar beam, a ray shows every tile it passes
through up to and including the first obstacle it meets, and nothing beyond. So a tile
is seen when it lies on some ray (as its target or on the way) and every tile that ray
meets before it is free; walls and furniture are seen, what they hide is not, and a tile
counts as seen only through tiles that were seen too (which keeps every input honest: it
depends on seen tiles alone).

Where a ray passes exactly through a corner point shared by four tiles, it touches the two
tiles beside its path there only at that point. They count as the env's diagonal-move
rule counts the side tiles of a diagonal move: by default they neither stop the ray nor
are seen by it (a ray squeezes between two diagonally touching obstacles, as a diagonal
move does); with ``block_corner_cutting`` the ray meets both there, and either one, an
obstacle, stops it.

Everything here depends on the radius and metric only, so it is built once per sensor:
the footprint's offsets, and for each offset the minimal sets of tiles that must be free
for it to be seen (one per ray that meets it), as bit sets over the footprint (``bits``)
for the numba kernel and as 0/1 matrices (``matrices``) for the torch one. A step then
costs ``K`` tile reads to mark which footprint tiles are obstacles, and per unknown tile
a few bit-set tests of ``W = ceil(n_bits / 64)`` words (one word up to Euclidean radius 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import torch

#: Footprint shapes: a Euclidean disc ``dr^2 + dc^2 <= r^2`` or a Chebyshev square
#: ``max(|dr|, |dc|) <= r``.
SENSOR_METRICS = ("lidar", "euclidean", "chebyshev")

Cell = tuple[int, int]


def ray_path(d_row: int, d_col: int, block_corner_cutting: bool = False) -> list[tuple[Cell, ...]]:
    """The tiles the ray from ``(0, 0)`` to ``(d_row, d_col)`` meets before its target, in order.

    Each step of the list is one crossed tile, or, with ``block_corner_cutting``, the two
    tiles a corner point touches (met at once). Exact integer arithmetic: with its length
    scaled to ``2 |d_row| |d_col|``, the segment crosses the row borders at
    ``(2k + 1) |d_col|`` and the column borders at ``(2m + 1) |d_row|``; a row and a
    column border crossed at once is a corner point.
    """
    a, b = abs(d_row), abs(d_col)
    sr, sc = (d_row > 0) - (d_row < 0), (d_col > 0) - (d_col < 0)
    # max(., 1): a straight ray has borders of one kind only, which must not tie.
    events = sorted([((2 * k + 1) * max(b, 1), 0) for k in range(a)]
                    + [((2 * m + 1) * max(a, 1), 1) for m in range(b)])
    path: list[tuple[Cell, ...]] = []
    r = c = 0
    i = 0
    while i < len(events):
        if i + 1 < len(events) and events[i + 1][0] == events[i][0]:  # a corner point
            if block_corner_cutting:
                path.append(((r + sr, c), (r, c + sc)))
            r, c = r + sr, c + sc
            i += 2
        else:
            r, c = (r + sr, c) if events[i][1] == 0 else (r, c + sc)
            i += 1
        path.append(((r, c),))
    return path[:-1]  # the last tile entered is the target


def ray_cells(d_row: int, d_col: int) -> tuple[list[Cell], list[Cell]]:
    """``(crossed, grazed)``: the tiles whose inside the ray crosses (in order, the end tiles
    left out) and the tiles it only touches at a corner point."""
    crossed = [step[0] for step in ray_path(d_row, d_col)]
    grazed = [cell for step in ray_path(d_row, d_col, True) if len(step) == 2 for cell in step]
    return crossed, grazed


def footprint(radius: int, metric: str) -> np.ndarray:
    """int64 ``[K, 2]``: every offset the sensor reaches, the robot's own tile first, then by
    (squared length, d_row, d_col).

    ``lidar``: the tiles a disc of radius ``radius`` around the robot's centre reaches into
    (the nearest point of the tile within range, tile sides 1); ``euclidean``: the tiles whose
    centre is within range; ``chebyshev``: the square of side ``2 * radius + 1``.
    """
    span = np.arange(-radius, radius + 1)
    dr, dc = (a.ravel() for a in np.meshgrid(span, span, indexing="ij"))
    if metric == "lidar":
        near_r, near_c = np.maximum(np.abs(dr) - 0.5, 0.0), np.maximum(np.abs(dc) - 0.5, 0.0)
        keep = near_r * near_r + near_c * near_c <= radius * radius
    elif metric == "euclidean":
        keep = dr * dr + dc * dc <= radius * radius
    else:
        keep = np.ones_like(dr, dtype=bool)
    dr, dc = dr[keep], dc[keep]
    order = np.lexsort((dc, dr, dr * dr + dc * dc))
    return np.ascontiguousarray(np.stack((dr[order], dc[order]), axis=-1).astype(np.int64))


def reveal_sets(offsets: np.ndarray, block_corner_cutting: bool) -> list[list[frozenset[int]]]:
    """Per offset, the minimal sets of offsets that must all be free for a ray to show it.

    Every ray of the footprint contributes, for each tile it meets (its target included),
    the set of tiles it meets before that one; a set that holds another set of the same
    tile is left out (the smaller one shows the tile whenever the larger does).
    """
    index = {(int(r), int(c)): k for k, (r, c) in enumerate(offsets)}
    found: list[set[frozenset[int]]] = [set() for _ in offsets]
    for r, c in offsets:
        # Every tile a ray meets lies in the box spanned by the ray, nearer than its target:
        # inside the footprint for both metrics.
        path = [tuple(index[cell] for cell in step) for step in ray_path(int(r), int(c), block_corner_cutting)]
        path.append((index[(int(r), int(c))],))
        before: frozenset[int] = frozenset()
        for step in path:
            for k in step:
                found[k].add(before)
            before = before | frozenset(step)
    return [sorted((s for s in sets if not any(o < s for o in sets)), key=lambda s: (len(s), sorted(s)))
            for sets in found]


@dataclass(frozen=True, eq=False)
class SensorRays:
    """The precomputed rays of one ``(radius, metric)``; see the module docstring.

    Attributes:
        radius: the range in tiles (>= 1).
        metric: ``"lidar"``, ``"euclidean"`` or ``"chebyshev"`` (see :func:`footprint`).
        offsets: int64 ``[K, 2]`` ``(d_row, d_col)``, ``offsets[0] = (0, 0)``.
        sets: per diagonal rule (False, True), per offset, its minimal sets of tiles that
            must be free (``reveal_sets``), as indices into ``offsets``.
        n_bits: offsets ``0 .. n_bits - 1`` hold every tile of every set.
    """

    radius: int
    metric: str
    offsets: np.ndarray
    sets: tuple[list[list[frozenset[int]]], list[list[frozenset[int]]]]
    n_bits: int

    @property
    def size(self) -> int:
        """``K``, the tiles of the footprint (the robot's own included)."""
        return int(self.offsets.shape[0])

    def bits(self, block_corner_cutting: bool) -> tuple[np.ndarray, np.ndarray]:
        """``(start, bits)`` for the numba kernel: offset ``k``'s sets are rows
        ``start[k] .. start[k+1] - 1`` of ``bits`` (uint64 ``[S, W]``, bit ``j`` = offset ``j``)."""
        return _packed(self, bool(block_corner_cutting))

    def matrices(self, block_corner_cutting: bool, device: torch.device | str = "cpu"
                 ) -> tuple[torch.Tensor, torch.Tensor]:
        """``(tiles, owner)`` for the torch kernel, float32: ``tiles [n_bits, S]`` is 1 where
        offset ``j`` belongs to set ``s``, ``owner [S, K]`` 1 where set ``s`` is offset ``k``'s.

        ``obstacle [N, n_bits] @ tiles`` counts the obstacles in each set exactly (small
        integers); a tile is seen where one of its sets counts none."""
        sets = self.sets[bool(block_corner_cutting)]
        flat = [(k, s) for k, tile_sets in enumerate(sets) for s in tile_sets]
        tiles = torch.zeros((self.n_bits, len(flat)), dtype=torch.float32)
        owner = torch.zeros((len(flat), self.size), dtype=torch.float32)
        for i, (k, s) in enumerate(flat):
            tiles[sorted(s), i] = 1.0
            owner[i, k] = 1.0
        return tiles.to(device), owner.to(device)

    @classmethod
    def build(cls, radius: int, metric: str = "lidar") -> "SensorRays":
        """The rays of a sensor (cached: one build per ``(radius, metric)`` and process).

        Raises:
            ValueError: a radius that is not an integer >= 1, or an unknown metric.
        """
        if isinstance(radius, bool) or not isinstance(radius, (int, np.integer)) or radius < 1:
            raise ValueError(f"sensor_radius: expected an integer >= 1 (tiles) or None (the full map), "
                             f"got {radius!r}")
        if metric not in SENSOR_METRICS:
            raise ValueError(f"sensor_metric: expected one of {list(SENSOR_METRICS)}, got {metric!r}")
        return _build(int(radius), metric)


@cache
def _build(radius: int, metric: str) -> SensorRays:
    offsets = footprint(radius, metric)
    sets = (reveal_sets(offsets, False), reveal_sets(offsets, True))
    n_bits = 1 + max((j for rule in sets for tile in rule for s in tile for j in s), default=0)
    return SensorRays(radius, metric, offsets, sets, n_bits)


@cache
def _packed(rays: SensorRays, block_corner_cutting: bool) -> tuple[np.ndarray, np.ndarray]:
    sets = rays.sets[block_corner_cutting]
    start = np.zeros(rays.size + 1, dtype=np.int64)
    start[1:] = np.cumsum([len(s) for s in sets])
    bits = np.zeros((int(start[-1]), (rays.n_bits + 63) // 64), dtype=np.uint64)
    for row, s in enumerate(s for tile in sets for s in tile):
        for j in s:
            bits[row, j // 64] |= np.uint64(1) << np.uint64(j % 64)
    return start, bits
