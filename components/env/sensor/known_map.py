"""What a robot can tell from its known map: frontiers, reachable tiles, whether it is done.

Plain numpy on one map ``[H, W]`` (the env's ``"known"`` row), for planners and tests; the
env computes ``"known_done"`` with the batched kernels. Moves are judged on the known
map by the env's rule (SPEC section 2), an unknown tile counted as free: it may be.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from components.env.constants import DELTAS, DIRTY, OBSTACLE, UNKNOWN


def move_open(known: np.ndarray, r: int, c: int, a: int, block_corner_cutting: bool) -> bool:
    """Whether the move from ``(r, c)`` in heading ``a`` may succeed, as far as ``known`` tells."""
    h, w = known.shape
    nr, nc = r + DELTAS[a][0], c + DELTAS[a][1]
    if not (0 <= nr < h and 0 <= nc < w) or known[nr, nc] == OBSTACLE:
        return False
    return not (block_corner_cutting and a % 2 == 1 and OBSTACLE in (known[r, nc], known[nr, c]))


def frontier_mask(known: np.ndarray, block_corner_cutting: bool = False) -> np.ndarray:
    """bool ``[H, W]``: the frontier, every known free tile with a move into an unknown tile."""
    h, w = known.shape
    out = np.zeros((h, w), dtype=bool)
    for r, c in zip(*np.nonzero(known < OBSTACLE)):
        out[r, c] = any(move_open(known, r, c, a, block_corner_cutting)
                        and known[r + DELTAS[a][0], c + DELTAS[a][1]] == UNKNOWN for a in range(8))
    return out


def known_reachable(known: np.ndarray, start: tuple[int, int], block_corner_cutting: bool = False) -> np.ndarray:
    """bool ``[H, W]``: the known free tiles reachable from ``start`` over known free tiles."""
    h, w = known.shape
    seen = np.zeros((h, w), dtype=bool)
    seen[start] = True
    queue = deque([tuple(start)])
    while queue:
        r, c = queue.popleft()
        for a in range(8):
            nr, nc = r + DELTAS[a][0], c + DELTAS[a][1]
            if move_open(known, r, c, a, block_corner_cutting) and known[nr, nc] < OBSTACLE and not seen[nr, nc]:
                seen[nr, nc] = True
                queue.append((nr, nc))
    return seen


def robot_knows_done(known: np.ndarray, position: tuple[int, int], block_corner_cutting: bool = False) -> bool:
    """The definition of ``"known_done"``: no known dirty tile, and no frontier tile reachable
    from ``position`` over known free tiles (the env's kernel computes the same, cheaper)."""
    if (known == DIRTY).any():
        return False
    return not (frontier_mask(known, block_corner_cutting) & known_reachable(known, position,
                                                                              block_corner_cutting)).any()
