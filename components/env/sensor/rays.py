"""The range sensor's geometry: the tiles it reaches, and the tiles that can hide each one.

Line of sight is exact: tile ``o`` (an offset from the robot's tile) is seen when the
straight segment from the robot's tile centre to ``o``'s centre crosses no obstacle tile.
``o`` itself may be an obstacle (walls are seen). Where the segment passes exactly
through a corner point shared by four tiles, it touches the two tiles beside its path
there only at that point; they count as the env's diagonal-move rule counts the side
tiles of a diagonal move: by default they never block (a ray squeezes between two
diagonally touching obstacles, as a diagonal move does), with ``block_corner_cutting``
either of them blocks.

Everything here depends on the radius and metric only, so it is built once per sensor:
the footprint's offsets, and for each offset the set of offsets that can hide it, as a
bit set (``bits``) for the numba kernel and as a 0/1 matrix (``blocker_matrix``) for the
torch one. A step then costs ``K`` tile reads to find which footprint tiles are
obstacles, and ``K`` bit-set tests (``K * W`` words, ``W = ceil(n_bits / 64)``) to find
which tiles are seen; one word up to 64 offsets (Euclidean radius 4 has 49).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import torch

#: Footprint shapes: a Euclidean disc ``dr^2 + dc^2 <= r^2`` or a Chebyshev square
#: ``max(|dr|, |dc|) <= r``.
SENSOR_METRICS = ("euclidean", "chebyshev")

Cell = tuple[int, int]


def ray_cells(d_row: int, d_col: int) -> tuple[list[Cell], list[Cell]]:
    """The tiles the segment from ``(0, 0)`` to ``(d_row, d_col)`` (tile centres) meets on its way.

    Returns ``(crossed, grazed)``: the tiles whose inside the segment crosses (the two end
    tiles left out) in order, and the tiles it only touches at a corner point. Exact
    integer arithmetic: with its length scaled to ``2 |d_row| |d_col|``, the segment crosses
    the row borders at ``(2k + 1) |d_col|`` and the column borders at ``(2m + 1) |d_row|``;
    a row and a column border crossed at once is a corner point.
    """
    a, b = abs(d_row), abs(d_col)
    sr, sc = (d_row > 0) - (d_row < 0), (d_col > 0) - (d_col < 0)
    # max(., 1): a straight ray has borders of one kind only, which must not tie.
    events = sorted([((2 * k + 1) * max(b, 1), 0) for k in range(a)]
                    + [((2 * m + 1) * max(a, 1), 1) for m in range(b)])
    crossed: list[Cell] = []
    grazed: list[Cell] = []
    r = c = 0
    i = 0
    while i < len(events):
        t = events[i][0]
        if i + 1 < len(events) and events[i + 1][0] == t:  # a row and a column border at once
            grazed += [(r + sr, c), (r, c + sc)]
            r, c = r + sr, c + sc
            i += 2
        else:
            r, c = (r + sr, c) if events[i][1] == 0 else (r, c + sc)
            i += 1
        crossed.append((r, c))
    return crossed[:-1], grazed  # the last tile entered is the target


def footprint(radius: int, metric: str) -> np.ndarray:
    """int64 ``[K, 2]``: every offset the sensor reaches, the robot's own tile first, then by
    (squared length, d_row, d_col)."""
    span = np.arange(-radius, radius + 1)
    dr, dc = (a.ravel() for a in np.meshgrid(span, span, indexing="ij"))
    keep = dr * dr + dc * dc <= radius * radius if metric == "euclidean" else np.ones_like(dr, dtype=bool)
    dr, dc = dr[keep], dc[keep]
    order = np.lexsort((dc, dr, dr * dr + dc * dc))
    return np.ascontiguousarray(np.stack((dr[order], dc[order]), axis=-1).astype(np.int64))


@dataclass(frozen=True, eq=False)
class SensorRays:
    """The precomputed rays of one ``(radius, metric)``; see the module docstring.

    Attributes:
        radius: the range in tiles (>= 1).
        metric: ``"euclidean"`` or ``"chebyshev"``.
        offsets: int64 ``[K, 2]`` ``(d_row, d_col)``, ``offsets[0] = (0, 0)``.
        crossed, grazed: per offset, the indices (into ``offsets``) of the tiles its ray
            crosses and touches at a corner (``ray_cells``).
        n_bits: offsets ``0 .. n_bits - 1`` include every tile that can hide another.
        bits_default, bits_strict: uint64 ``[K, W]``: bit ``j`` of offset ``k`` is set when
            offset ``j`` hides ``k`` if it is an obstacle, without and with
            ``block_corner_cutting`` (the latter adds the grazed tiles).
    """

    radius: int
    metric: str
    offsets: np.ndarray
    crossed: tuple[tuple[int, ...], ...]
    grazed: tuple[tuple[int, ...], ...]
    n_bits: int
    bits_default: np.ndarray
    bits_strict: np.ndarray

    @property
    def size(self) -> int:
        """``K``, the tiles of the footprint (the robot's own included)."""
        return int(self.offsets.shape[0])

    def bits(self, block_corner_cutting: bool) -> np.ndarray:
        """The bit sets of the env's diagonal rule."""
        return self.bits_strict if block_corner_cutting else self.bits_default

    def blocker_matrix(self, block_corner_cutting: bool, device: torch.device | str = "cpu") -> torch.Tensor:
        """float32 ``[n_bits, K]``: 1 where offset ``j`` (row) hides offset ``k`` (column).

        ``obstacle [N, n_bits] @ matrix`` counts the obstacles on each ray, exactly (small
        integers), so a tile is seen where the count is 0."""
        out = torch.zeros((self.n_bits, self.size), dtype=torch.float32)
        for k in range(self.size):
            for j in self.crossed[k] + (self.grazed[k] if block_corner_cutting else ()):
                out[j, k] = 1.0
        return out.to(device)

    @classmethod
    def build(cls, radius: int, metric: str = "euclidean") -> "SensorRays":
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
    index = {(int(r), int(c)): k for k, (r, c) in enumerate(offsets)}
    crossed, grazed = [], []
    for r, c in offsets:
        through, corners = ray_cells(int(r), int(c))
        # Every tile a ray meets lies in the box spanned by the ray, nearer than its target:
        # inside the footprint for both metrics.
        crossed.append(tuple(index[cell] for cell in through))
        grazed.append(tuple(index[cell] for cell in corners))
    n_bits = 1 + max((j for ray in crossed + grazed for j in ray), default=0)
    words = (n_bits + 63) // 64

    def pack(rays: list[tuple[int, ...]]) -> np.ndarray:
        bits = np.zeros((len(offsets), words), dtype=np.uint64)
        for k, ray in enumerate(rays):
            for j in ray:
                bits[k, j // 64] |= np.uint64(1) << np.uint64(j % 64)
        return bits

    strict = [a + b for a, b in zip(crossed, grazed)]
    return SensorRays(radius, metric, offsets, tuple(crossed), tuple(grazed), n_bits, pack(crossed), pack(strict))
