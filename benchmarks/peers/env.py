"""A peer's own batched env of the ``empty5x5`` task: what an SB3 or CleanRL user would write.

``benchmarks/training/vs_peers.py`` holds its peers to the best they could do, and a skilled user of
stable-baselines3 or CleanRL would not step this project's TorchRL env: they would write a
batched numba env of their own. ``PeerCleaningEnv`` is that env, and it takes nothing from
``components/`` (the caller hands it a map's reachable tiles and start, e.g. from a loaded
``GridMap``): one fused numba kernel a step moves every robot, scores the step, shapes the
reward, writes the observation, and resets the rows whose episode ended.

The rules are those of ``CleaningEnv`` under ``variant=all`` (``tests/benchmarks/test_peer_env.py``
holds it equal, step for step):

- step: the action is the heading to turn to and move in (0..7 counter-clockwise from east,
  rows down); a move off the map or into an obstacle (or, with ``block_corner_cutting``, a
  diagonal past an obstacle side tile) stays put. Reward: the entered tile's (dirty 0,
  clean -1, blocked -2) plus -0.5 per 45-degree unit turned. Terminated when no reachable
  dirty tile is left, truncated (if not terminated) at ``max_steps`` steps.
- observation, float32 ``[N, D]``: the reward of the 8 tiles around the robot in action
  order (TL), the heading one-hot, then DNUT: the nearest dirty tile by path distance (ties:
  smallest row, then col), ``encoding="raw"``: its offset ``(d_row, d_col)`` (D = 18), or
  ``encoding="step"``: the first move of a shortest path there (of those, the one closest in
  angle to the offset, then the lowest action) and ``d / (d + 2)`` (D = 19); zeros when no
  dirty tile is left.
- shaped reward (RS): a streak ``k`` per env, 0 at reset, ``k + 1`` after a step whose env
  reward (``streak_source="tile"``: tile reward) is ``>= 0`` and 0 otherwise (capped where
  ``base**k`` nears float32's max); the reward is ``env reward + base**k``, summed in float64
  and stored in float32.
- auto-reset: ``step`` returns the next observation where an episode goes on and the reset
  one where it ended; ``terminal_obs`` holds every row's observation before any reset.
- starts: ``"fixed"`` (the map's start and heading) or ``"random"`` (a reachable tile and a
  heading drawn at every reset). Random starts draw from a ``torch.Generator`` the way
  ``CleaningEnv`` does (a float64 uniform scaled to the tile count, then a heading), so one
  seed gives both envs the same starts.

The elite set (ES) is the learner's business (``benchmarks/peers/cleanrl.py``); it changes
nothing in the env.
"""

from __future__ import annotations

import math
import types

import numba
import numpy as np
import torch

DIRTY, CLEAN, OBSTACLE = 0, 1, 2
DELTAS = np.array([(0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1)], dtype=np.int64)
STRAIGHT_M = 0.5
ENCODINGS = {"raw": 0, "step": 1}
#: ``d / (d + DISTANCE_SCALE)``: the squashed path distance of the ``step`` encoding.
DISTANCE_SCALE = 2.0
_F32_MAX = float(np.finfo(np.float32).max)
#: From this many envs the step kernel runs in parallel over rows.
PARALLEL_MIN_ENVS = 256


def streak_cap(base: float, max_steps: int) -> int:
    """The largest ``k`` with ``base**k <= float32 max / 1000`` (RS's cap); for ``base <= 1`` no cap
    is needed, and a streak never outlasts an episode: ``max_steps``."""
    if base <= 1.0:
        return max_steps
    k = int(math.floor(math.log(_F32_MAX / 1e3) / math.log(base)))
    while k > 0 and base ** k > _F32_MAX / 1e3:
        k -= 1
    return k


@numba.njit(inline="always", cache=True)
def _blocked(g, r, c, a, block):
    h, w = g.shape
    nr = r + DELTAS[a, 0]
    nc = c + DELTAS[a, 1]
    if nr < 0 or nr >= h or nc < 0 or nc >= w or g[nr, nc] == OBSTACLE:
        return True
    if block and (a & 1) == 1:
        return g[r, nc] == OBSTACLE or g[nr, c] == OBSTACLE
    return False


@numba.njit(inline="always", cache=True)
def _observe(g, r, c, hd, values, block, order, dist, encoding, out, i):
    """Row ``i`` of ``out``: 8 tile rewards, heading one-hot, DNUT."""
    w = g.shape[1]
    for a in range(8):
        if _blocked(g, r, c, a, block):
            out[i, a] = values[2]
        else:
            out[i, a] = values[g[r + DELTAS[a, 0], c + DELTAS[a, 1]]]
        out[i, 8 + a] = 0.0
    out[i, 8 + hd] = 1.0
    p = r * w + c
    target = -1
    for j in range(order.shape[1]):
        q = order[p, j]
        if q < 0:
            break
        if g[q // w, q % w] == DIRTY:
            target = q
            break
    if target < 0:
        for j in range(16, out.shape[1]):
            out[i, j] = 0.0
        return
    dr = target // w - r
    dc = target % w - c
    if encoding == 0:
        out[i, 16] = dr
        out[i, 17] = dc
        return
    d = dist[p, target]
    best = -1
    best_score = -np.inf
    for a in range(8):
        if _blocked(g, r, c, a, block):
            continue
        q = (r + DELTAS[a, 0]) * w + c + DELTAS[a, 1]
        if dist[target, q] != d - 1:
            continue
        score = (DELTAS[a, 0] * float(dr) + DELTAS[a, 1] * float(dc)) / math.sqrt(
            float(DELTAS[a, 0] * DELTAS[a, 0] + DELTAS[a, 1] * DELTAS[a, 1]))
        if score > best_score:
            best = a
            best_score = score
    out[i, 16] = DELTAS[best, 0]
    out[i, 17] = DELTAS[best, 1]
    out[i, 18] = d / (d + DISTANCE_SCALE)


@numba.njit(inline="always", cache=True)
def _reset_row(i, r, c, hd, init_grid, n_dirty, grid, pos, heading, steps, dirty, streak):
    grid[i] = init_grid
    grid[i, r, c] = CLEAN
    pos[i, 0] = r
    pos[i, 1] = c
    heading[i] = hd
    steps[i] = 0
    dirty[i] = n_dirty - 1
    streak[i] = 0


def _step(grid, pos, heading, steps, dirty, streak, action, max_steps, rewards, block, powers, k_cap, streak_tile,
          init_grid, n_dirty, start, start_heading, reset_inline, values, order, dist, encoding,
          obs, terminal_obs, reward, terminated, truncated):
    """Step every row in place; observe; reset ended rows when ``reset_inline`` (fixed starts).
    Returns the number of actions outside 0..7 (those rows are left as they were)."""
    n = grid.shape[0]
    bad = 0
    for i in numba.prange(n):
        a = action[i]
        if a < 0 or a >= 8:
            bad += 1
            continue
        g = grid[i]
        r = pos[i, 0]
        c = pos[i, 1]
        d = abs(a - heading[i])
        t = min(d, 8 - d)
        if _blocked(g, r, c, a, block):
            tile = rewards[2]
        else:
            r = r + DELTAS[a, 0]
            c = c + DELTAS[a, 1]
            if g[r, c] == DIRTY:
                tile = rewards[0]
                g[r, c] = CLEAN
                dirty[i] -= 1
            else:
                tile = rewards[1]
            pos[i, 0] = r
            pos[i, 1] = c
        heading[i] = a
        steps[i] += 1
        env_reward = np.float32(tile + rewards[3] * t)
        k = streak[i] + 1 if (tile if streak_tile else env_reward) >= 0 else 0
        if k > k_cap:
            k = k_cap
        streak[i] = k
        shaped = np.float64(env_reward) + powers[k]
        reward[i] = np.float32(min(max(shaped, -3.4028234663852886e38), 3.4028234663852886e38))
        term = dirty[i] == 0
        trunc = (not term) and steps[i] >= max_steps
        terminated[i] = term
        truncated[i] = trunc
        _observe(g, r, c, a, values, block, order, dist, encoding, terminal_obs, i)
        if (term or trunc) and reset_inline:
            _reset_row(i, start[0], start[1], start_heading, init_grid, n_dirty, grid, pos, heading, steps,
                       dirty, streak)
            _observe(grid[i], start[0], start[1], start_heading, values, block, order, dist, encoding, obs, i)
        else:
            for j in range(obs.shape[1]):
                obs[i, j] = terminal_obs[i, j]
    return bad


def _reset(rows, starts, start_headings, init_grid, n_dirty, grid, pos, heading, steps, dirty, streak,
           values, block, order, dist, encoding, obs):
    """Reset ``rows`` to ``starts`` (``[K, 2]``) and ``start_headings`` (``[K]``); observe them."""
    for j in numba.prange(rows.shape[0]):
        i = rows[j]
        r = starts[j, 0]
        c = starts[j, 1]
        _reset_row(i, r, c, start_headings[j], init_grid, n_dirty, grid, pos, heading, steps, dirty, streak)
        _observe(grid[i], r, c, start_headings[j], values, block, order, dist, encoding, obs, i)


def _serial_and_parallel(fn):
    """``fn`` compiled serial and parallel, each a copy under its own name (numba's disk cache keys
    a function by name, not by ``parallel=``, so two variants of one function would share code)."""
    out = []
    for parallel in (False, True):
        copy = types.FunctionType(fn.__code__, fn.__globals__, f"{fn.__name__}_{parallel}", fn.__defaults__,
                                  fn.__closure__)
        copy.__qualname__ = f"peer{fn.__qualname__}_{'parallel' if parallel else 'serial'}"
        out.append(numba.njit(parallel=parallel, cache=True, nogil=True)(copy))
    return tuple(out)


_STEP = _serial_and_parallel(_step)
_RESET = _serial_and_parallel(_reset)


@numba.njit(cache=True)
def _path_tables(reachable, block, dist, order):
    """All-pairs path distances over the reachable tiles (-1: none) and, per tile, the reachable
    tiles sorted by (distance, row, col) (-1 past the last)."""
    h, w = reachable.shape
    f = h * w
    g = np.where(reachable, DIRTY, OBSTACLE).astype(np.int8)
    queue = np.empty(f, dtype=np.int64)
    for p in range(f):
        if not reachable[p // w, p % w]:
            continue
        dist[p, p] = 0
        queue[0] = p
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            for a in range(8):
                if not _blocked(g, u // w, u % w, a, block):
                    v = (u // w + DELTAS[a, 0]) * w + u % w + DELTAS[a, 1]
                    if dist[p, v] < 0:
                        dist[p, v] = dist[p, u] + 1
                        queue[tail] = v
                        tail += 1
        n = 0
        for level in range(f):
            for q in range(f):  # increasing flat index: (row, col) order within a level
                if dist[p, q] == level:
                    order[p, n] = q
                    n += 1
            if n == tail:
                break


class PeerCleaningEnv:
    """``n_envs`` cleaning robots on one map, stepped by one numba kernel; numpy in, numpy out.

    Args:
        reachable: bool ``[H, W]``, the tiles the start reaches (everything else is obstacle).
        start: the map's start ``(row, col)``; ``heading``: its start heading.
        n_envs, max_steps: batch size and episode cap.
        start_mode: ``"fixed"`` or ``"random"`` (see the module docstring).
        rewards: ``(dirty, clean, obstacle, per_turn)``.
        shaping_base: RS's ``R``.
        encoding: DNUT's ``"raw"`` or ``"step"``.
        block_corner_cutting: the diagonal rule.
        streak_source: what RS's streak reads: ``"reward"`` (the env reward, so a turn breaks
            a streak) or ``"tile"`` (the tile reward alone).
        seed: the random starts' generator seed.
    """

    def __init__(self, reachable: np.ndarray, start: tuple[int, int], heading: int, n_envs: int, *,
                 max_steps: int = 500, start_mode: str = "fixed",
                 rewards: tuple[float, float, float, float] = (0.0, -1.0, -2.0, -0.5), shaping_base: float = 1.5,
                 encoding: str = "raw", block_corner_cutting: bool = False, streak_source: str = "reward",
                 seed: int = 0) -> None:
        if start_mode not in ("fixed", "random"):
            raise ValueError(f"start_mode: expected 'fixed' or 'random', got {start_mode!r}")
        if streak_source not in ("reward", "tile"):
            raise ValueError(f"streak_source: expected 'reward' or 'tile', got {streak_source!r}")
        self.streak_tile = streak_source == "tile"
        if encoding not in ENCODINGS:
            raise ValueError(f"encoding: expected one of {list(ENCODINGS)}, got {encoding!r}")
        reachable = np.ascontiguousarray(reachable, dtype=np.bool_)
        h, w = reachable.shape
        self.n_envs, self.max_steps, self.start_mode = int(n_envs), int(max_steps), start_mode
        self.block = bool(block_corner_cutting)
        self.encoding = ENCODINGS[encoding]
        self.obs_dim = 18 if encoding == "raw" else 19
        self.rewards = np.array(rewards, dtype=np.float64)
        self.values = np.array(rewards[:3], dtype=np.float32)
        self.k_cap = min(streak_cap(float(shaping_base), int(max_steps)), int(max_steps))
        self.powers = np.power(float(shaping_base), np.arange(self.k_cap + 1, dtype=np.float64))
        self.init_grid = np.where(reachable, DIRTY, OBSTACLE).astype(np.int8)
        self.n_dirty = int(reachable.sum())
        self.free_index = torch.from_numpy(np.flatnonzero(reachable.ravel()).astype(np.int64))
        self.width = w
        self.start = np.array(start, dtype=np.int64)
        self.start_heading = int(heading)
        self.dist = np.full((h * w, h * w), -1, dtype=np.int32)
        self.order = np.full((h * w, h * w), -1, dtype=np.int32)
        _path_tables(reachable, self.block, self.dist, self.order)
        n = self.n_envs
        self.grid = np.zeros((n, h, w), dtype=np.int8)
        self.pos = np.zeros((n, 2), dtype=np.int64)
        self.heading = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.dirty = np.zeros(n, dtype=np.int64)
        self.streak = np.zeros(n, dtype=np.int64)
        self.obs = np.zeros((n, self.obs_dim), dtype=np.float32)
        self.terminal_obs = np.zeros_like(self.obs)
        self.reward = np.zeros(n, dtype=np.float32)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self.truncated = np.zeros(n, dtype=np.bool_)
        self._parallel = n >= PARALLEL_MIN_ENVS
        self.rng = torch.Generator()
        self.seed(seed)

    @classmethod
    def from_map(cls, gmap, n_envs: int, **kwargs) -> "PeerCleaningEnv":
        """From anything with ``reachable``, ``start`` and ``heading`` (e.g. a loaded ``GridMap``)."""
        return cls(np.asarray(gmap.reachable), tuple(gmap.start), int(gmap.heading), n_envs, **kwargs)

    def seed(self, seed: int) -> None:
        self.rng.manual_seed(int(seed))

    def _starts(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        if self.start_mode == "fixed":
            return np.tile(self.start, (k, 1)), np.full(k, self.start_heading, dtype=np.int64)
        u = torch.rand(k, generator=self.rng, dtype=torch.float64)
        flat = self.free_index[(u * self.n_dirty).long()].numpy()
        heading = torch.randint(8, (k,), generator=self.rng).numpy()
        return np.stack((flat // self.width, flat % self.width), axis=-1), heading

    def _reset_rows(self, rows: np.ndarray) -> None:
        starts, headings = self._starts(rows.shape[0])
        _RESET[self._parallel](rows, starts, headings, self.init_grid, self.n_dirty, self.grid, self.pos,
                               self.heading, self.steps, self.dirty, self.streak, self.values, self.block,
                               self.order, self.dist, self.encoding, self.obs)

    def reset(self) -> np.ndarray:
        """Reset every row; the observations ``[N, D]`` (the env's own buffer: copy to keep)."""
        self._reset_rows(np.arange(self.n_envs, dtype=np.int64))
        return self.obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step every row; ``(obs, shaped rewards, terminated, truncated)``, each ``[N, ...]``.

        ``obs`` is the reset observation where an episode ended; ``self.terminal_obs`` the
        observation before it. The arrays are the env's own buffers, overwritten by the next step.
        """
        actions = np.ascontiguousarray(actions, dtype=np.int64).reshape(self.n_envs)
        inline = self.start_mode == "fixed"
        bad = _STEP[self._parallel](self.grid, self.pos, self.heading, self.steps, self.dirty, self.streak, actions,
                                    self.max_steps, self.rewards, self.block, self.powers, self.k_cap,
                                    self.streak_tile,
                                    self.init_grid, self.n_dirty, self.start, self.start_heading, inline,
                                    self.values, self.order, self.dist, self.encoding, self.obs,
                                    self.terminal_obs, self.reward, self.terminated, self.truncated)
        if bad:
            raise ValueError(f"actions: expected headings in 0..7, got values {np.unique(actions).tolist()}")
        if not inline:
            rows = np.flatnonzero(self.terminated | self.truncated)
            if rows.size:
                self._reset_rows(rows)
        return self.obs, self.reward, self.terminated, self.truncated


def greedy_check(env: PeerCleaningEnv, act, cap: int) -> tuple[bool, int]:
    """One greedy episode from a reset of ``env`` (one row): ``(cleaned, steps)``, ``steps`` at most
    ``cap``. ``act`` maps observations ``[1, D]`` (numpy) to actions (anything ``np.asarray`` takes)."""
    obs = env.reset()
    for step in range(1, cap + 1):
        obs, _, terminated, truncated = env.step(np.asarray(act(obs)))
        if terminated[0] or truncated[0]:
            return bool(terminated[0]), step
    return False, cap
