"""The step rules of SPEC section 2 in vectorised torch: the backend for non-CPU devices.

Same contract as ``kernel_numba.step_kernel`` (and tested to give identical
trajectories): reads the previous state, returns the next one in new tensors.
"""

from __future__ import annotations

import math

import torch

from components.env.constants import CLEAN, DELTAS, DIRTY, N_HEADINGS, OBSTACLE, STRAIGHT_M


def step_torch(grid: torch.Tensor, pos: torch.Tensor, heading: torch.Tensor, steps: torch.Tensor,
               dirty: torch.Tensor, action: torch.Tensor, max_steps: int,
               rewards: tuple[float, float, float, float], block_corner_cutting: bool
               ) -> dict[str, torch.Tensor]:
    """One step for every env; returns the next state and the per-step outputs (all ``[N]``)."""
    n, h, w = grid.shape
    deltas = torch.tensor(DELTAS, dtype=torch.long, device=grid.device)
    d = (action - heading).abs()
    turns = torch.minimum(d, N_HEADINGS - d)
    target = pos + deltas[action]
    nr, nc = target[:, 0], target[:, 1]
    inside = (nr >= 0) & (nr < h) & (nc >= 0) & (nc < w)
    rows = torch.arange(n, device=grid.device)
    flat = grid.view(n, h * w)

    def tile_at(r: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        idx = (r.clamp(0, h - 1) * w + c.clamp(0, w - 1))
        return torch.where(ok, flat[rows, idx], torch.full_like(flat[rows, idx], OBSTACLE))

    target_tile = tile_at(nr, nc)
    blocked = ~inside | (target_tile == OBSTACLE)
    diagonal = (action & 1) == 1
    if block_corner_cutting:
        side = (tile_at(pos[:, 0], nc) == OBSTACLE) | (tile_at(nr, pos[:, 1]) == OBSTACLE)
        blocked = blocked | (diagonal & side)
    fresh = ~blocked & (target_tile == DIRTY)
    r_dirty, r_clean, r_obstacle, r_turn = rewards
    tile_reward = torch.where(blocked, r_obstacle, torch.where(fresh, r_dirty, r_clean)).float()
    new_pos = torch.where(blocked.unsqueeze(-1), pos, target)
    new_grid = grid.clone()
    fresh_rows = rows[fresh]
    new_grid.view(n, h * w)[fresh_rows, nr[fresh] * w + nc[fresh]] = CLEAN
    new_dirty = dirty - fresh.long()
    new_steps = steps + 1
    diag_m, straight_m = STRAIGHT_M * math.sqrt(2.0), STRAIGHT_M
    distance = torch.where(blocked, 0.0, torch.where(diagonal, diag_m, straight_m)).float()
    terminated = new_dirty == 0
    return {
        "grid": new_grid, "pos": new_pos, "heading": action.clone(), "steps": new_steps,
        "dirty": new_dirty, "reward": tile_reward + r_turn * turns.float(), "tile_reward": tile_reward,
        "turns": turns, "distance": distance, "collision": blocked, "new_tile": fresh,
        "terminated": terminated, "truncated": ~terminated & (new_steps >= max_steps),
    }


def reset_torch(mask: torch.Tensor, map_id: torch.Tensor, start: torch.Tensor,
                start_heading: torch.Tensor, bank_grid: torch.Tensor, bank_dirty: torch.Tensor,
                grid: torch.Tensor, pos: torch.Tensor, heading: torch.Tensor, steps: torch.Tensor,
                dirty: torch.Tensor) -> None:
    """Reset the rows where ``mask`` is True, in place (same contract as ``reset_kernel``)."""
    rows = mask.nonzero().squeeze(-1)
    if rows.numel() == 0:
        return
    m = map_id[rows]
    g = bank_grid[m].clone()
    r, c = start[rows, 0], start[rows, 1]
    g[torch.arange(rows.numel(), device=g.device), r, c] = CLEAN
    grid[rows] = g
    pos[rows] = start[rows]
    heading[rows] = start_heading[rows]
    steps[rows] = 0
    dirty[rows] = bank_dirty[m] - 1


def shift(x: torch.Tensor, dr: int, dc: int) -> torch.Tensor:
    """``out[..., r, c] = x[..., r - dr, c - dc]`` (False / 0 outside): moves every tile of
    ``[N, H, W]`` masks by ``(dr, dc)``; the torch kernels' neighbour lookup."""
    out = torch.zeros_like(x)
    h, w = x.shape[-2:]
    out[:, max(dr, 0):h + min(dr, 0), max(dc, 0):w + min(dc, 0)] = \
        x[:, max(-dr, 0):h + min(-dr, 0), max(-dc, 0):w + min(-dc, 0)]
    return out
