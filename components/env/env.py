"""``CleaningEnv``: the batched TorchRL environment of a cleaning robot on a tile grid."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from components.env import kernel_numba, kernel_torch
from components.env.constants import (
    DEFAULT_MAX_STEPS,
    N_HEADINGS,
    REWARD_CLEAN,
    REWARD_DIRTY,
    REWARD_OBSTACLE,
    REWARD_PER_TURN,
    UNKNOWN,
)
from components.env.grid_pool import GridPool
from components.env.map_bank import MapBank
from components.env.maps.grid_map import GridMap
from components.env.sensor import SENSOR_METRICS, SensorRays
from components.env.sensor import kernel_numba as sensor_numba
from components.env.sensor import kernel_torch as sensor_torch

STARTS = ("fixed", "random")
MAP_SAMPLINGS = ("cycle", "random")
BACKENDS = ("auto", "numba", "torch")
#: Per-step report keys (SPEC section 3), each ``[N, 1]``; never touched by shaping.
STAT_KEYS = ("tile_reward", "turns", "distance", "collision", "new_tile", "dirty_left")


def _check_choice(name: str, value: str, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise ValueError(f"{name}: expected one of {list(allowed)}, got {value!r}")
    return value


class CleaningEnv(EnvBase):
    """A cleaning robot on a grid of dirty, clean and obstacle tiles, batched over N envs.

    Each row of the batch holds one map of the bank (maps of different sizes are padded
    with obstacles to one size). The step rules are SPEC section 2; the CPU runs them in
    a parallel numba kernel, other devices in vectorised torch (identical trajectories).

    Observation (full state; transforms build what a policy sees):
        ``"grid"`` int8 ``[N, H, W]``: 0 dirty, 1 clean, 2 obstacle (padding and free tiles
        the start cannot reach are obstacles). ``"position"`` int64 ``[N, 2]`` as
        ``(row, col)``. ``"heading"`` int64 ``[N]``, 0..7 counter-clockwise from east.
        ``"map_id"`` int64 ``[N]``: the row's map in ``env.bank``. ``"step_count"`` int64
        ``[N, 1]``. Per-step reports, ``[N, 1]`` each: ``"tile_reward"`` (float),
        ``"turns"`` (45-degree units, int64), ``"distance"`` (metres, float),
        ``"collision"`` (bool), ``"new_tile"`` (bool), ``"dirty_left"`` (int64).
        With a range sensor (``sensor_radius``) also ``"known"`` int8 ``[N, H, W]``, the
        known map: the grid's code where a tile has been seen (cleaned tiles read 1),
        ``UNKNOWN`` (3) where never; and ``"known_done"`` bool ``[N, 1]``: no known dirty
        tile and no frontier reachable over known free tiles (the robot itself could know
        it is done; it implies ``"terminated"``). ``docs/sensor.md`` has the rules.
    Action:
        ``"action"`` int64 ``[N]`` in 0..7: the heading to turn to and move in.
    Reward:
        ``"reward"`` float ``[N, 1]``: tile reward (dirty 0, clean -1, obstacle or wall -2)
        plus -0.5 per 45-degree unit turned (all configurable).
    Termination:
        ``"terminated"`` when no reachable dirty tile is left; ``"truncated"`` at
        ``max_steps`` steps; ``"done"`` is either.

    Args:
        maps: one map or several (rows cycle through them or draw one at every reset).
        n_envs: batch size N.
        max_steps: the episode cap (the paper: 500 on 5x5).
        start: ``"fixed"`` (each map's own start) or ``"random"`` (a uniformly drawn
            reachable tile and heading at every reset).
        map_sampling: ``"cycle"`` (row i holds map i mod M) or ``"random"`` (draw at reset).
        block_corner_cutting: also block a diagonal move past an obstacle side tile.
        reward_dirty, reward_clean, reward_obstacle, reward_per_turn: the reward table.
        pad_to: padded ``(H, W)`` (default: the largest map's size).
        device: torch device of every tensor.
        backend: ``"auto"`` (numba on CPU, torch elsewhere), ``"numba"`` or ``"torch"``.
        seed: seed of the env's own generator (starts and map draws).
        sensor_radius: None (default): the robot knows the full map, today's env exactly,
            no ``"known"`` key. An integer ``r >= 1``: a range sensor of ``r`` tiles whose
            rays, like a lidar's, show every tile up to the first obstacle, a bumper that
            marks what the robot drives into, and the known map they build.
        sensor_metric: the sensor's footprint: ``"lidar"`` (the default: every tile a disc of
            radius ``r`` around the robot's centre reaches into, so radius 1 holds the 8 tiles
            a move can enter), ``"euclidean"`` (the tiles whose centre is within the disc,
            ``dr^2 + dc^2 <= r^2``) or ``"chebyshev"`` (a square, ``max(|dr|, |dc|) <= r``).
    """

    def __init__(self, maps: GridMap | Sequence[GridMap], n_envs: int = 1, *,
                 max_steps: int = DEFAULT_MAX_STEPS, start: str = "fixed",
                 map_sampling: str = "cycle", block_corner_cutting: bool = False,
                 reward_dirty: float = REWARD_DIRTY, reward_clean: float = REWARD_CLEAN,
                 reward_obstacle: float = REWARD_OBSTACLE, reward_per_turn: float = REWARD_PER_TURN,
                 pad_to: tuple[int, int] | None = None, device: torch.device | str | None = None,
                 backend: str = "auto", seed: int | None = None, sensor_radius: int | None = None,
                 sensor_metric: str = "lidar") -> None:
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise ValueError(f"n_envs: expected a positive integer, got {n_envs!r}")
        if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps: expected a positive integer, got {max_steps!r}")
        device = torch.device("cpu" if device is None else device)
        super().__init__(device=device, batch_size=torch.Size([n_envs]))
        self.start_mode = _check_choice("start", start, STARTS)
        self.map_sampling = _check_choice("map_sampling", map_sampling, MAP_SAMPLINGS)
        backend = _check_choice("backend", backend, BACKENDS)
        self.backend = ("numba" if device.type == "cpu" else "torch") if backend == "auto" else backend
        if self.backend == "numba" and device.type != "cpu":
            raise ValueError(f"backend: expected 'torch' or 'auto' on device {device}, got 'numba' (CPU only)")
        self.n_envs = n_envs
        self.max_steps = max_steps
        self.block_corner_cutting = bool(block_corner_cutting)
        self.rewards = (float(reward_dirty), float(reward_clean), float(reward_obstacle), float(reward_per_turn))
        self._rewards_arr = np.array(self.rewards, dtype=np.float64)
        maps = (maps,) if isinstance(maps, GridMap) else tuple(maps)
        self.bank = MapBank.build(maps, self.block_corner_cutting, pad_to, device)
        # (row, col) of each map's reachable tiles, on the CPU where the random starts are drawn.
        free, width = self.bank.free_index.cpu(), self.bank.shape[1]
        self._free_tiles = torch.stack((free // width, free % width), dim=-1)
        self.sensor_metric = _check_choice("sensor_metric", sensor_metric, SENSOR_METRICS)
        self.sensor = None if sensor_radius is None else SensorRays.build(sensor_radius, sensor_metric)
        self.sensor_radius = None if self.sensor is None else self.sensor.radius
        if self.sensor is not None:
            self._rays = (torch.from_numpy(self.sensor.offsets).to(device),
                          *self.sensor.matrices(self.block_corner_cutting, device))
        self._rng = torch.Generator()
        self._set_seed(seed)
        self._make_specs()
        self._alloc_state()

    # ----------------------------------------------------------------- set-up
    @property
    def maps(self) -> tuple[GridMap, ...]:
        return self.bank.maps

    @property
    def grid_shape(self) -> tuple[int, int]:
        return self.bank.shape

    def _make_specs(self) -> None:
        n, (h, w), dev = self.n_envs, self.bank.shape, self.device
        col = (n, 1)
        self.observation_spec = Composite(
            grid=Bounded(0, 2, shape=(n, h, w), dtype=torch.int8, device=dev),
            position=Bounded(0, max(h, w) - 1, shape=(n, 2), dtype=torch.int64, device=dev),
            heading=Bounded(0, N_HEADINGS - 1, shape=(n,), dtype=torch.int64, device=dev),
            map_id=Unbounded(shape=(n,), dtype=torch.int64, device=dev),
            step_count=Unbounded(shape=col, dtype=torch.int64, device=dev),
            tile_reward=Unbounded(shape=col, dtype=torch.float32, device=dev),
            turns=Bounded(0, N_HEADINGS // 2, shape=col, dtype=torch.int64, device=dev),
            distance=Unbounded(shape=col, dtype=torch.float32, device=dev),
            collision=Categorical(2, shape=col, dtype=torch.bool, device=dev),
            new_tile=Categorical(2, shape=col, dtype=torch.bool, device=dev),
            dirty_left=Unbounded(shape=col, dtype=torch.int64, device=dev),
            shape=(n,), device=dev,
        )
        if self.sensor is not None:
            self.observation_spec["known"] = Bounded(0, UNKNOWN, shape=(n, h, w), dtype=torch.int8, device=dev)
            self.observation_spec["known_done"] = Categorical(2, shape=col, dtype=torch.bool, device=dev)
        self.action_spec = Categorical(N_HEADINGS, shape=(n,), dtype=torch.int64, device=dev)
        self.reward_spec = Unbounded(shape=col, dtype=torch.float32, device=dev)
        self.done_spec = Composite(
            done=Categorical(2, shape=col, dtype=torch.bool, device=dev),
            terminated=Categorical(2, shape=col, dtype=torch.bool, device=dev),
            truncated=Categorical(2, shape=col, dtype=torch.bool, device=dev),
            shape=(n,), device=dev,
        )

    def _alloc_state(self) -> None:
        n, (h, w), dev = self.n_envs, self.bank.shape, self.device
        self._grid = torch.zeros((n, h, w), dtype=torch.int8, device=dev)
        self._grids = GridPool()  # each step's new grid, in memory earlier steps' grids freed
        self._pos = torch.zeros((n, 2), dtype=torch.int64, device=dev)
        self._heading = torch.zeros((n,), dtype=torch.int64, device=dev)
        self._steps = torch.zeros((n,), dtype=torch.int64, device=dev)
        self._dirty = torch.zeros((n,), dtype=torch.int64, device=dev)
        self._map_id = torch.arange(n, device=dev) % len(self.bank)
        # Rows that have been reset at least once: stepping any other row reads no state.
        self._started = torch.zeros((n,), dtype=torch.bool, device=dev)
        self._all_started = False
        if self.sensor is not None:
            self._known = torch.full((n, h, w), UNKNOWN, dtype=torch.int8, device=dev)
            self._known_done = torch.zeros((n,), dtype=torch.bool, device=dev)

    def _set_seed(self, seed: int | None) -> None:
        # Generator.seed() draws a fresh seed for this generator only (torch.seed() would
        # also reseed the global generator behind the user's back).
        if seed is None:
            self._rng.seed()
        else:
            self._rng.manual_seed(int(seed))

    # ----------------------------------------------------------------- reset
    def _draw_starts(self, rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Start tiles and headings for every row (only ``rows`` are drawn when random)."""
        bank = self.bank
        if self.map_sampling == "random" and len(bank) > 1:
            drawn = torch.randint(len(bank), (rows.numel(),), generator=self._rng)
            self._map_id[rows] = drawn.to(self.device)
        m = self._map_id
        start, heading = bank.start[m], bank.heading[m]  # indexing copies: the bank stays as it is
        if self.start_mode == "random" and rows.numel():
            mr = m[rows].cpu()
            u = torch.rand(rows.numel(), generator=self._rng, dtype=torch.float64)
            pick = (u * bank.reachable.cpu()[mr]).long()
            start[rows] = self._free_tiles[mr, pick].to(self.device)
            heading[rows] = torch.randint(N_HEADINGS, (rows.numel(),), generator=self._rng).to(self.device)
        return start, heading

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        n = self.n_envs
        mask = None if tensordict is None else tensordict.get("_reset", None)
        mask = torch.ones(n, dtype=torch.bool, device=self.device) if mask is None else mask.reshape(n).to(self.device)
        rows = mask.nonzero().squeeze(-1)
        start, heading = self._draw_starts(rows)
        # Fresh tensors: the previous step's tensordict still holds the old ones.
        state = [self._grid.clone(), self._pos.clone(), self._heading.clone(), self._steps.clone(),
                 self._dirty.clone()]
        bank = self.bank
        if self.backend == "numba":
            kernel_numba.reset_kernel(mask.numpy(), self._map_id.numpy(), start.numpy(), heading.numpy(),
                                      bank.grid.numpy(), bank.reachable.numpy(), *(t.numpy() for t in state))
        else:
            kernel_torch.reset_torch(mask, self._map_id, start, heading, bank.grid, bank.reachable, *state)
        self._grid, self._pos, self._heading, self._steps, self._dirty = state
        if self.sensor is not None:
            self._sense_reset(mask)
        if not self._all_started:
            self._started |= mask
            self._all_started = bool(self._started.all())
        col = (n, 1)
        zeros_f = torch.zeros(col, dtype=torch.float32, device=self.device)
        false = torch.zeros(col, dtype=torch.bool, device=self.device)
        return self._pack({
            "tile_reward": zeros_f, "turns": torch.zeros(col, dtype=torch.int64, device=self.device),
            "distance": zeros_f.clone(), "collision": false, "new_tile": false.clone(),
            "done": false.clone(), "terminated": false.clone(), "truncated": false.clone(),
        })

    def _pack(self, out: dict[str, torch.Tensor]) -> TensorDictBase:
        out.update(grid=self._grid, position=self._pos, heading=self._heading,
                   map_id=self._map_id.clone(), step_count=self._steps.unsqueeze(-1),
                   dirty_left=self._dirty.unsqueeze(-1))
        if self.sensor is not None:
            out.update(known=self._known, known_done=self._known_done.unsqueeze(-1))
        return TensorDict._new_unsafe(out, batch_size=self.batch_size, device=self.device)

    # ----------------------------------------------------------------- step
    def _action(self, tensordict: TensorDictBase) -> torch.Tensor:
        action = tensordict.get("action")
        if action.shape != (self.n_envs,):
            if action.shape == (self.n_envs, 1):
                action = action.squeeze(-1)
            else:
                raise ValueError(f"action: expected shape ({self.n_envs},) of headings 0..7, "
                                 f"got {tuple(action.shape)}")
        if action.dtype.is_floating_point or action.dtype == torch.bool:
            raise TypeError(f"action: expected an integer tensor of headings 0..7, got {action.dtype}")
        return action if action.dtype == torch.int64 else action.long()

    def _check_started(self) -> None:
        if not self._all_started:
            rows = (~self._started).nonzero().flatten().tolist()
            shown = ", ".join(map(str, rows[:8])) + (", ..." if len(rows) > 8 else "")
            raise RuntimeError(f"step: expected reset() before step(), got step() with {len(rows)} of "
                               f"{self.n_envs} rows never reset (rows {shown}); call env.reset() first")

    def rollout(self, max_steps: int | None, *args, **kwargs) -> TensorDictBase:
        """TorchRL's ``rollout``, with ``max_steps`` checked first (``rollout(0)`` has no steps to stack)."""
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int)
                                      or max_steps < 1):
            raise ValueError(f"rollout: expected max_steps a positive integer (steps to play), got {max_steps!r}")
        return super().rollout(max_steps, *args, **kwargs)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._check_started()
        action = self._action(tensordict)
        if self.backend == "numba":
            out = self._step_numba(action)
        else:
            if ((action < 0) | (action >= N_HEADINGS)).any():
                raise ValueError(f"action: expected headings in 0..7, got values {action.unique().tolist()}")
            out = kernel_torch.step_torch(self._grid, self._pos, self._heading, self._steps, self._dirty,
                                          action, self.max_steps, self.rewards, self.block_corner_cutting)
        self._grid, self._pos, self._heading = out.pop("grid"), out.pop("pos"), out.pop("heading")
        self._steps, self._dirty = out.pop("steps"), out.pop("dirty")
        if self.sensor is not None:
            self._sense_step(action, out["collision"], out["new_tile"])
        out = {k: v.unsqueeze(-1) for k, v in out.items()}
        out["done"] = out["terminated"] | out["truncated"]
        return self._pack(out)

    def _step_numba(self, action: torch.Tensor) -> dict[str, torch.Tensor]:
        n, dev = self.n_envs, self.device
        f32, i64, b = torch.float32, torch.int64, torch.bool
        out = {
            "grid": self._grids.copy_of(self._grid), "pos": torch.empty_like(self._pos),
            "heading": torch.empty_like(self._heading), "steps": torch.empty_like(self._steps),
            "dirty": torch.empty_like(self._dirty), "reward": torch.empty(n, dtype=f32, device=dev),
            "tile_reward": torch.empty(n, dtype=f32, device=dev), "turns": torch.empty(n, dtype=i64, device=dev),
            "distance": torch.empty(n, dtype=f32, device=dev), "collision": torch.empty(n, dtype=b, device=dev),
            "new_tile": torch.empty(n, dtype=b, device=dev), "terminated": torch.empty(n, dtype=b, device=dev),
            "truncated": torch.empty(n, dtype=b, device=dev),
        }
        bad = kernel_numba.step_kernel(
            self._grid.numpy(), self._pos.numpy(), self._heading.numpy(), self._steps.numpy(),
            self._dirty.numpy(), action.numpy(), self.max_steps, self._rewards_arr, self.block_corner_cutting,
            *(t.numpy() for t in out.values()))
        if bad:
            raise ValueError(f"action: expected headings in 0..7, got values {action.unique().tolist()}")
        return out

    # ----------------------------------------------------------------- sensor
    def _sense_reset(self, mask: torch.Tensor) -> None:
        """The known map of the rows of ``mask`` after their reset: what the start pose sees."""
        known = self._known.clone()  # the previous tensordict still holds the old one
        if self.backend == "numba":
            done = torch.empty_like(self._known_done)
            sensor_numba.sensor_reset_kernel(
                mask.numpy(), self._grid.numpy(), self._pos.numpy(), self._dirty.numpy(), self.sensor.offsets,
                *self.sensor.bits(self.block_corner_cutting), self.sensor.n_bits, self.block_corner_cutting,
                known.numpy(), done.numpy())
        else:
            done = sensor_torch.sensor_reset(mask, self._grid, self._pos, self._dirty, *self._rays,
                                             self.block_corner_cutting, known)
        self._known, self._known_done = known, done

    def _sense_step(self, action: torch.Tensor, collision: torch.Tensor, new_tile: torch.Tensor) -> None:
        """The known map after a step of the new state: seen from each new tile, bumps added."""
        known = self._known.clone()
        if self.backend == "numba":
            done = torch.empty_like(self._known_done)
            sensor_numba.sensor_step_kernel(
                self._grid.numpy(), self._pos.numpy(), action.numpy(), collision.numpy(), new_tile.numpy(),
                self._dirty.numpy(), self.sensor.offsets, *self.sensor.bits(self.block_corner_cutting),
                self.sensor.n_bits, self.block_corner_cutting, known.numpy(), done.numpy())
        else:
            done = sensor_torch.sensor_step(self._grid, self._pos, action, collision, new_tile, self._dirty,
                                            *self._rays, self.block_corner_cutting, known)
        self._known, self._known_done = known, done
