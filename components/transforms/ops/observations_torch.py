"""The observation kernels in vectorised torch: the path for non-CPU devices.

Same contracts as ``observations_numba`` (and tested to agree with them): ties by distance, then
row, then col; the same encodings; zeros where no dirty tile is left; on the known map
paths over known free tiles and frontier targets where no known dirty tile is left.
"""

from __future__ import annotations

import torch

from components.env.constants import DELTAS, DIRTY, OBSTACLE, UNKNOWN
from components.env.kernel_torch import shift as _shift


def _tile_codes(grid: torch.Tensor, rows: torch.Tensor, cols: torch.Tensor) -> torch.Tensor:
    """Codes at ``(rows, cols)`` ``[N, K]`` of ``grid [N, H, W]``; outside reads OBSTACLE."""
    n, h, w = grid.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    flat = rows.clamp(0, h - 1) * w + cols.clamp(0, w - 1)
    codes = torch.gather(grid.reshape(n, h * w), 1, flat)
    return torch.where(inside, codes, torch.full_like(codes, OBSTACLE))


def local_view(grid: torch.Tensor, pos: torch.Tensor, heading: torch.Tensor, values: torch.Tensor,
               block_corner_cutting: bool, offsets: torch.Tensor, with_heading: bool
               ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """``observations_numba.local_view_kernel`` in torch: ``([N, K] rewards, [N, 8] one-hot or None)``."""
    rows = pos[:, :1] + offsets[:, 0]
    cols = pos[:, 1:] + offsets[:, 1]
    codes = _tile_codes(grid, rows, cols).long()
    if block_corner_cutting:
        side_a = _tile_codes(grid, pos[:, :1].expand(-1, 8), cols[:, :8])
        side_b = _tile_codes(grid, rows[:, :8], pos[:, 1:].expand(-1, 8))
        diagonal = torch.arange(8, device=grid.device) % 2 == 1
        cut = diagonal & ((side_a == OBSTACLE) | (side_b == OBSTACLE))
        codes[:, :8] = torch.where(cut, OBSTACLE, codes[:, :8])
    rewards = values[codes]
    onehot = None
    if with_heading:
        onehot = torch.nn.functional.one_hot(heading, 8).to(torch.float32)
    return rewards, onehot


def encode(target: torch.Tensor, dist: torch.Tensor, pos: torch.Tensor, width: int,
           mode: int, scale: float) -> torch.Tensor:
    """Offsets to flat ``target [N]`` (-1: none) as ``[N, 2]`` raw or ``[N, 3]`` bounded."""
    found = (target >= 0).unsqueeze(-1)
    t = target.clamp(min=0)
    offset = torch.stack((t // width - pos[:, 0], t % width - pos[:, 1]), dim=-1).to(torch.float64)
    if mode == 0:
        out = offset
    elif mode == 2:  # raw offset and distance, for step_toward
        out = torch.cat((offset, dist.to(torch.float64).unsqueeze(-1)), dim=-1)
    else:  # float64 then float32, as the numba kernel
        norm = offset.square().sum(dim=-1, keepdim=True).sqrt()
        unit = torch.where(norm > 0, offset / norm.clamp(min=1e-12), torch.zeros_like(offset))
        d = dist.to(torch.float64).unsqueeze(-1)
        out = torch.cat((unit, d / (d + scale)), dim=-1)
    return torch.where(found, out, torch.zeros_like(out)).to(torch.float32)


def _pick(key: torch.Tensor, big: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Row-wise argmin of ``key [N, F]``; -1 where the minimum is ``big`` (nothing)."""
    best, idx = key.min(dim=1)
    return torch.where(best < big, idx, torch.full_like(idx, -1)), best


def nearest_by_table(grid: torch.Tensor, pos: torch.Tensor, map_id: torch.Tensor,
                     dist_table: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest dirty tile by path distance from an all-pairs table ``[M, F, F]``."""
    n, h, w = grid.shape
    f = h * w
    p = pos[:, 0] * w + pos[:, 1]
    dist = dist_table[map_id, p].long()
    big = (f + 1) * f
    flat = torch.arange(f, device=grid.device)
    ok = (grid.reshape(n, f) == DIRTY) & (dist >= 0)
    target, best = _pick(torch.where(ok, dist * f + flat, big), big)
    return target, torch.div(best, f, rounding_mode="floor")


def nearest_by_euclid(grid: torch.Tensor, pos: torch.Tensor, block_corner_cutting: bool = False
                      ) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest dirty tile by straight-line distance (exact: squared integer lengths); where
    none is left, the nearest frontier target."""
    n, h, w = grid.shape
    f = h * w
    flat = torch.arange(f, device=grid.device)
    d2 = (flat // w - pos[:, :1]) ** 2 + (flat % w - pos[:, 1:]) ** 2
    big = (h * h + w * w + 1) * f
    target, best = _pick(torch.where(grid.reshape(n, f) == DIRTY, d2 * f + flat, big), big)
    rows = (target < 0).nonzero().squeeze(-1)
    if rows.numel() and bool((grid[rows] == UNKNOWN).any()):
        targets = frontier_targets(grid[rows], block_corner_cutting).reshape(-1, f)
        target[rows], best[rows] = _pick(torch.where(targets, d2[rows] * f + flat, big), big)
    return target, torch.div(best, f, rounding_mode="floor").to(torch.float64).sqrt()


def _grow(frontier: torch.Tensor, open_: torch.Tensor, block_corner_cutting: bool) -> torch.Tensor:
    """Every tile one move from a ``frontier`` tile (obstacles and seen tiles not yet removed);
    ``open_`` marks the tiles that are not obstacles, for the side tiles of a diagonal."""
    grown = torch.zeros_like(frontier)
    for a, (dr, dc) in enumerate(DELTAS):
        step = _shift(frontier, dr, dc)
        if block_corner_cutting and a % 2 == 1:
            step &= _shift(open_, dr, 0) & _shift(open_, 0, dc)  # both side tiles open
        grown |= step
    return grown


def frontier_targets(grid: torch.Tensor, block_corner_cutting: bool) -> torch.Tensor:
    """bool ``[N, H, W]``: the unknown tiles a move from a known free tile enters."""
    return (grid == UNKNOWN) & _grow(grid < OBSTACLE, grid != OBSTACLE, block_corner_cutting)


def step_toward(grid: torch.Tensor, pos: torch.Tensor, raw: torch.Tensor, block_corner_cutting: bool,
                scale: float) -> torch.Tensor:
    """``observations_numba.step_toward`` in torch: ``raw [N, 3]`` (offset, distance) to ``(s_row, s_col, d/(d+scale))``."""
    n, h, w = grid.shape
    d = raw[:, 2].long()
    found = d > 0
    open_, free = grid != OBSTACLE, grid < OBSTACLE  # free: known free (the target may be unknown)
    rows = torch.arange(n, device=grid.device)
    level = torch.full((n, h, w), -1, dtype=torch.long, device=grid.device)
    t_r = (pos[:, 0] + raw[:, 0].long()).clamp(0, h - 1)
    t_c = (pos[:, 1] + raw[:, 1].long()).clamp(0, w - 1)
    frontier = torch.zeros_like(free)
    frontier[rows[found], t_r[found], t_c[found]] = True
    level[frontier] = 0
    for depth in range(1, int(d.max()) if bool(found.any()) else 0):
        frontier = _grow(frontier, open_, block_corner_cutting) & free & (level < 0) \
            & (depth <= d - 1).view(n, 1, 1)
        level[frontier] = depth
    deltas = torch.tensor(DELTAS, device=grid.device)
    nr, nc = pos[:, :1] + deltas[:, 0], pos[:, 1:] + deltas[:, 1]
    blocked = _tile_codes(grid, nr, nc) == OBSTACLE
    if block_corner_cutting:
        side = (_tile_codes(grid, pos[:, :1].expand(-1, 8), nc) == OBSTACLE) \
            | (_tile_codes(grid, nr, pos[:, 1:].expand(-1, 8)) == OBSTACLE)
        blocked |= (torch.arange(8, device=grid.device) % 2 == 1) & side
    inside = (nr >= 0) & (nr < h) & (nc >= 0) & (nc < w)
    lvl = torch.gather(level.reshape(n, h * w), 1, (nr.clamp(0, h - 1) * w + nc.clamp(0, w - 1)))
    ok = ~blocked & inside & (lvl == (d - 1).unsqueeze(-1))
    dd = deltas.to(torch.float64)
    score = (dd[:, 0] * raw[:, :1] + dd[:, 1] * raw[:, 1:2]) / dd.square().sum(dim=-1).sqrt()
    best = torch.where(ok, score, torch.full_like(score, -torch.inf)).argmax(dim=1)
    df = d.to(torch.float64)
    out = torch.stack((dd[best, 0], dd[best, 1], df / (df + scale)), dim=-1)
    return torch.where(found.unsqueeze(-1), out, torch.zeros_like(out)).to(torch.float32)


def nearest_by_bfs(grid: torch.Tensor, pos: torch.Tensor, block_corner_cutting: bool
                   ) -> tuple[torch.Tensor, torch.Tensor]:
    """Nearest dirty tile by path distance: a level-by-level wavefront over all envs; where
    none is reachable, the nearest frontier target (one move past the wavefront)."""
    n, h, w = grid.shape
    f = h * w
    open_, free = grid != OBSTACLE, grid < OBSTACLE
    dirty, unknown = grid == DIRTY, grid == UNKNOWN
    partial = bool(unknown.any())
    rows = torch.arange(n, device=grid.device)
    seen = torch.zeros_like(free)
    seen[rows, pos[:, 0], pos[:, 1]] = True
    frontier = seen.clone()
    target = torch.full((n,), -1, dtype=torch.long, device=grid.device)
    dist = torch.zeros(n, dtype=torch.long, device=grid.device)
    front, front_d = target.clone(), dist.clone()
    flat = torch.arange(f, device=grid.device)
    for level in range(f):
        hit = (frontier & dirty).reshape(n, f)
        new = hit.any(dim=1) & (target < 0)
        if new.any():
            first = torch.where(hit, flat, f).min(dim=1).values
            target = torch.where(new, first, target)
            dist = torch.where(new, level, dist)
        if bool((target >= 0).all()) or not bool(frontier.any()):
            break
        grown = _grow(frontier, open_, block_corner_cutting)
        if partial:
            into = (grown & unknown).reshape(n, f)
            new = into.any(dim=1) & (front < 0)
            front = torch.where(new, torch.where(into, flat, f).min(dim=1).values, front)
            front_d = torch.where(new, level + 1, front_d)
        frontier = grown & free & ~seen & (target < 0).view(n, 1, 1)
        seen |= frontier
    none = target < 0
    return torch.where(none, front, target), torch.where(none, front_d, dist)
