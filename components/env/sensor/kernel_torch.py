"""The range sensor in vectorised torch: the known map for non-CPU devices.

Same contract as ``kernel_numba`` beside it (and tested to give identical known maps):
the caller passes a fresh copy of the previous known map, written in place.
"""

from __future__ import annotations

import torch

from components.env.constants import DELTAS, OBSTACLE, UNKNOWN
from components.env.kernel_torch import shift


def sense(grid: torch.Tensor, pos: torch.Tensor, known: torch.Tensor, rows: torch.Tensor,
          offsets: torch.Tensor, tiles: torch.Tensor, owner: torch.Tensor) -> None:
    """Write into ``known [N, H, W]`` every footprint tile the rows ``rows`` see from ``pos``.

    ``offsets`` int64 ``[K, 2]`` and the float32 matrices ``tiles [n_bits, S]`` and
    ``owner [S, K]`` are ``SensorRays.offsets`` and ``SensorRays.matrices``: a tile is seen
    where one of its sets holds no obstacle (outside the grid counts as one).
    """
    if rows.numel() == 0:
        return
    n, h, w = grid.shape
    tr = pos[rows, :1] + offsets[:, 0]
    tc = pos[rows, 1:] + offsets[:, 1]
    inside = (tr >= 0) & (tr < h) & (tc >= 0) & (tc < w)
    flat = tr.clamp(0, h - 1) * w + tc.clamp(0, w - 1)
    codes = torch.gather(grid.reshape(n, h * w)[rows], 1, flat)
    obstacle = (~inside | (codes == OBSTACLE))[:, :tiles.shape[0]]
    clear = ((obstacle.to(torch.float32) @ tiles) < 0.5).to(torch.float32)
    seen = inside & ((clear @ owner) > 0.5)
    who = rows.unsqueeze(-1).expand_as(flat)
    known.view(n, h * w)[who[seen], flat[seen]] = codes[seen]


def bump(grid: torch.Tensor, pos: torch.Tensor, action: torch.Tensor, collision: torch.Tensor,
         known: torch.Tensor, block_corner_cutting: bool) -> None:
    """Mark in ``known`` the obstacle tile (inside the grid) that blocked each blocked row,
    unless a side tile blocked its diagonal first (``block_corner_cutting``)."""
    n, h, w = grid.shape
    deltas = torch.tensor(DELTAS, dtype=torch.long, device=grid.device)
    target = pos + deltas[action]
    tr, tc = target[:, 0], target[:, 1]
    rows = torch.arange(n, device=grid.device)
    flat_grid = grid.reshape(n, h * w)

    def tile(r: torch.Tensor, c: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        inside = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        flat = r.clamp(0, h - 1) * w + c.clamp(0, w - 1)
        return inside & (flat_grid[rows, flat] == OBSTACLE), flat

    hit, flat = tile(tr, tc)
    hit &= collision
    if block_corner_cutting:
        by_side = tile(pos[:, 0], tc)[0] | tile(tr, pos[:, 1])[0]
        hit &= ~((action % 2 == 1) & by_side)
    known.view(n, h * w)[rows[hit], flat[hit]] = OBSTACLE


def frontier_tiles(known: torch.Tensor, block_corner_cutting: bool) -> torch.Tensor:
    """bool ``[N, H, W]``: known free tiles with a move (judged on ``known``, unknown tiles
    counted as free) into an unknown tile."""
    free = known < OBSTACLE
    unknown = known == UNKNOWN
    open_ = known != OBSTACLE
    out = torch.zeros_like(free)
    for a, (dr, dc) in enumerate(DELTAS):
        into = shift(unknown, -dr, -dc)  # the tile one move away is unknown
        if block_corner_cutting and a % 2 == 1:
            into &= shift(open_, 0, -dc) & shift(open_, -dr, 0)
        out |= into
    return out & free


def known_done(known: torch.Tensor, dirty: torch.Tensor, block_corner_cutting: bool) -> torch.Tensor:
    """bool ``[N]``: no dirty tile left and no frontier in the known map (as the numba kernel)."""
    done = dirty == 0
    rows = done.nonzero().squeeze(-1)
    if rows.numel():
        open_frontier = frontier_tiles(known[rows], block_corner_cutting).flatten(1).any(dim=1)
        done[rows] = ~open_frontier
    return done


def sensor_reset(mask: torch.Tensor, grid: torch.Tensor, pos: torch.Tensor, dirty: torch.Tensor,
                 offsets: torch.Tensor, tiles: torch.Tensor, owner: torch.Tensor, block_corner_cutting: bool,
                 known: torch.Tensor) -> torch.Tensor:
    """Rows of ``mask``: ``known`` all unknown, then the start view; returns ``known_done``."""
    rows = mask.nonzero().squeeze(-1)
    known[rows] = UNKNOWN
    sense(grid, pos, known, rows, offsets, tiles, owner)
    return known_done(known, dirty, block_corner_cutting)


def sensor_step(grid: torch.Tensor, pos: torch.Tensor, action: torch.Tensor, collision: torch.Tensor,
                new_tile: torch.Tensor, dirty: torch.Tensor, offsets: torch.Tensor, tiles: torch.Tensor,
                owner: torch.Tensor, block_corner_cutting: bool, known: torch.Tensor) -> torch.Tensor:
    """After a step: rows on a new tile sense (the others saw it all before), blocked rows
    bump; returns ``known_done``."""
    bump(grid, pos, action, collision, known, block_corner_cutting)
    sense(grid, pos, known, new_tile.nonzero().squeeze(-1), offsets, tiles, owner)
    return known_done(known, dirty, block_corner_cutting)
