"""Boustrophedon cellular decomposition (Choset) of a room's tiles, and each cell's lanes.

A sweep line moves over the grid column by column. In each column the tiles to cover
form runs of consecutive rows, the line's *segments*. A segment continues the cell of
the previous column's segment it overlaps when that overlap is one-to-one; wherever the
number of segments changes (a critical point: an obstacle starts or ends, the room
widens or narrows into several parts) the touching cells are closed and new ones
opened. Each cell is then a run of adjacent column segments that a robot sweeps with
back-and-forth lanes, one lane a segment, without leaving the cell.

Sweeping row by row is the same on the transposed grid (:func:`decompose` with
``axis=0``). Segments overlap when they share a row, i.e. touch with a side: tiles that
only touch diagonally start separate cells, so a cell's lanes are always joined by
straight or diagonal moves inside the cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

Tile = tuple[int, int]
#: ``(sweep index, first, last)``: the tiles ``first..last`` (inclusive) of one column
#: (``axis=1``) or row (``axis=0``).
Segment = tuple[int, int, int]


@dataclass(frozen=True)
class Cell:
    """One cell of the decomposition: segments of consecutive sweep lines.

    Attributes:
        segments: ``(line, first, last)`` in sweep order (line indices consecutive).
        axis: 1 for a column sweep (lanes are columns), 0 for a row sweep (lanes are rows).
    """

    segments: tuple[Segment, ...]
    axis: int

    @property
    def size(self) -> int:
        """Number of tiles."""
        return sum(last - first + 1 for _, first, last in self.segments)

    def tiles(self) -> list[Tile]:
        """Every tile as ``(row, col)``, lane by lane."""
        return [t for i in range(len(self.segments)) for t in self.lane(i, True)]

    def crosswise(self) -> "Cell | None":
        """The same tiles as one cell of the other sweep direction (lanes turned 90 degrees),
        or ``None`` when they do not form one (a line across would hold two segments)."""
        tiles = np.array(self.tiles())
        r0, c0 = (int(v) for v in tiles.min(axis=0))
        mask = np.zeros(tuple(tiles.max(axis=0) - (r0, c0) + 1), dtype=bool)
        mask[tiles[:, 0] - r0, tiles[:, 1] - c0] = True
        cells = decompose(mask, 1 - self.axis)
        if len(cells) != 1:
            return None
        shift = c0 if self.axis == 0 else r0  # the other direction's lines are columns / rows
        offset = r0 if self.axis == 0 else c0
        return Cell(tuple((int(line) + shift, int(a) + offset, int(b) + offset) for line, a, b in cells[0].segments),
                    1 - self.axis)

    def lane(self, index: int, forward: bool) -> list[Tile]:
        """The tiles of lane ``index`` as ``(row, col)``, first to last (``forward``) or back."""
        line, first, last = self.segments[index]
        span = range(first, last + 1) if forward else range(last, first - 1, -1)
        return [(k, line) if self.axis == 1 else (line, k) for k in span]

    def sweep(self, variant: int) -> list[Tile]:
        """The cell's tiles in boustrophedon order for one of the 4 start corners.

        Args:
            variant: bit 1 set: lanes from the last segment to the first; bit 0 set: the
                first lane runs backwards (bottom to top, or right to left).
        """
        if not 0 <= variant < 4:
            raise ValueError(f"variant: expected 0..3, got {variant!r}")
        order = range(len(self.segments))
        if variant & 2:
            order = reversed(order)
        forward = not variant & 1
        tiles: list[Tile] = []
        for index in order:
            tiles += self.lane(index, forward)
            forward = not forward
        return tiles


def segments(mask: np.ndarray) -> list[list[tuple[int, int]]]:
    """Per column of ``mask``, its runs of True rows as ``(first, last)`` pairs."""
    out: list[list[tuple[int, int]]] = []
    for column in np.asarray(mask, dtype=bool).T:
        padded = np.concatenate(([False], column, [False])).astype(np.int8)
        edges = np.flatnonzero(np.diff(padded))
        out.append([(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])])
    return out


def _overlaps(a: tuple[int, int], b: tuple[int, int]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def _column_cells(mask: np.ndarray) -> list[list[Segment]]:
    """Cells of a column sweep over ``mask``, each a list of ``(col, first, last)``."""
    cells: list[list[Segment]] = []
    previous: list[tuple[int, int]] = []
    owner: list[int] = []  # cell index of each segment of the previous column
    for col, current in enumerate(segments(mask)):
        links = [[j for j, p in enumerate(previous) if _overlaps(p, s)] for s in current]
        fan_out = [sum(j in link for link in links) for j in range(len(previous))]
        new_owner = []
        for seg, link in zip(current, links):
            if len(link) == 1 and fan_out[link[0]] == 1:
                cell = owner[link[0]]
            else:  # a critical point: a split, a merge, or a segment appearing
                cell = len(cells)
                cells.append([])
            cells[cell].append((col, seg[0], seg[1]))
            new_owner.append(cell)
        previous, owner = current, new_owner
    return cells


def decompose(mask: np.ndarray, axis: int = 1) -> list[Cell]:
    """The boustrophedon cells of the True tiles of ``mask``.

    Args:
        mask: bool ``[H, W]``, the tiles to cover.
        axis: 1: sweep column by column (lanes are columns); 0: row by row (lanes are rows).

    Returns:
        The cells in the order the sweep line opens them; together they hold every True
        tile exactly once.

    Raises:
        ValueError: ``mask`` is not 2-D or ``axis`` is not 0 or 1.
    """
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask: expected a 2-D bool array, got shape {mask.shape}")
    if axis not in (0, 1):
        raise ValueError(f"axis: expected 0 (row sweep) or 1 (column sweep), got {axis!r}")
    cells = _column_cells(mask if axis == 1 else mask.T)
    return [Cell(tuple(c), axis) for c in cells]
