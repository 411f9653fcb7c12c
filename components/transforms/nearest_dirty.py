"""``NearestDirty``: the paper's DNUT input, where the nearest dirty tile lies."""

from __future__ import annotations

from typing import ClassVar

from collections.abc import Sequence

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded

from components.transforms.ops import observations_numba, observations_torch
from components.transforms.ops.common import (
    BACKENDS,
    GRID_KEY,
    StateObservation,
    base_env_of,
    batch_rows,
    block_corner_cutting_of,
    check_choice,
    use_numba,
)

METRICS = ("path", "euclidean")
ENCODINGS = ("raw", "bounded", "step")
#: The kernels' ``mode`` of each encoding (``step`` is computed as mode 2, then ``step_toward``).
_MODES = {"raw": 0, "bounded": 1, "step": 2}
#: Default size limit of the all-pairs tables of a map bank (beyond it: a BFS per env).
TABLE_MAX_BYTES = 128 * 2**20


def euclidean_offsets(height: int, width: int) -> np.ndarray:
    """Every ``(d_row, d_col)`` inside an ``H x W`` map, sorted by (length, d_row, d_col)."""
    dr, dc = np.meshgrid(np.arange(-(height - 1), height), np.arange(-(width - 1), width), indexing="ij")
    dr, dc = dr.ravel(), dc.ravel()
    order = np.lexsort((dc, dr, dr * dr + dc * dc))
    return np.ascontiguousarray(np.stack((dr[order], dc[order]), axis=-1).astype(np.int64))


class _PathTables:
    """All-pairs path tables of one map bank (see ``observations_numba.build_path_tables``)."""

    def __init__(self, bank, block_corner_cutting: bool) -> None:
        grid = bank.grid.cpu().numpy()
        m, h, w = grid.shape
        self.bank, self.block = bank, block_corner_cutting
        self.dist = torch.full((m, h * w, h * w), -1, dtype=torch.int16)
        self.order = torch.full((m, h * w, h * w), -1, dtype=torch.int16)
        observations_numba.build_path_tables(grid, block_corner_cutting, self.dist.numpy(), self.order.numpy())
        self._on_device: dict[torch.device, torch.Tensor] = {}

    def dist_on(self, device: torch.device) -> torch.Tensor:
        if device not in self._on_device:
            self._on_device[device] = self.dist.to(device)
        return self._on_device[device]


class NearestDirty(StateObservation):
    """The position of the nearest dirty tile relative to the robot (paper Fig. 8).

    Nearest by ``metric``: ``"path"``, the number of moves under the env's rules (8-connected
    BFS around obstacles, corner cutting as the env), or ``"euclidean"`` (straight line).
    Ties go to the smallest row, then the smallest col, so the choice is deterministic.

    On the known map of an env with a range sensor (``docs/sensor.md``) it is the nearest
    *known* dirty tile, paths running over known free tiles only; where none is known,
    the nearest *frontier target*: an unknown tile one move past the known free tiles (by
    path: one the robot can get to; by straight line: any). So the input always says
    where the next work is, and zeros mean the robot knows it is done.

    Adds (observation, at reset and every step):
        ``"nearest_dirty"`` float32; zeros when no dirty tile is left.
        ``encoding="raw"`` (the paper): ``[N, 2]``, the offset ``(d_row, d_col)`` in tiles.
        ``encoding="bounded"``: ``[N, 3]``, the unit vector ``(d_row, d_col) / |v|`` and the
        distance squashed to ``d / (d + distance_scale)`` in ``[0, 1)`` (``d`` in moves for
        ``"path"``, in tiles for ``"euclidean"``): it means the same on 5x5 and 40x40.
        ``encoding="step"`` (``metric="path"`` only): ``[N, 3]``, the first move of a
        shortest path to that tile as ``(d_row, d_col)`` in ``{-1, 0, 1}`` (of the moves
        that start one, the closest in angle to the straight line, then the lowest action)
        and the squashed path distance: where the tile lies *around obstacles*, so it never
        points into a wall; on an open floor it is the raw offset's direction.
    Reads:
        ``"grid"`` (``"known"`` when the env has a range sensor), ``"position"``,
        ``"map_id"`` of ``CleaningEnv``.

    Defaults, and why: the class defaults to the paper's literal ``encoding="raw"``; the
    pipeline's variants use ``"step"`` (``dnut.encoding`` in the config), because acting by
    argmax on ``living20`` every raw-offset policy trained on empty 5x5 rooms ended up
    pushing for ever into an obstacle the offset pointed through (a nearest dirty tile
    behind an obstacle never occurs in an empty 5x5), while ``"step"`` policies trained on
    furnished 5x5 rooms cleaned it with no collision (docs/RESULTS.md has the figures, 3
    seeds). Acting by sampling, the raw offset did clean living20, at 2-4x the distance.

    Speed: ``"path"`` precomputes, per map of ``env.bank`` (rebuilt when the env's bank
    object changes), every tile's reachable tiles sorted by (distance, row, col); a step
    then scans the robot tile's list to its first dirty entry. Banks whose tables would
    exceed ``table_max_bytes`` (``4 * M * (H*W)**2`` bytes), a transform used without a
    parent env, and any map input but the env's full ``"grid"`` (the tables hold the whole
    map: on the known map they would leak what was never seen) run an early-exit BFS per
    env instead. ``"euclidean"`` scans one offset
    list sorted by length.

    Args:
        metric: ``"path"`` or ``"euclidean"``.
        encoding: ``"raw"`` or ``"bounded"``.
        distance_scale: ``c`` of ``d / (d + c)`` (bounded encoding only), > 0.
        block_corner_cutting: the diagonal rule of the path metric; None reads the env's.
        table_max_bytes: size limit of the path tables.
        in_keys: the grid, position and map-id keys (None: the map key follows the env,
            ``StateObservation``).
        out_keys: the one output key.
        backend: ``"auto"`` (numba on CPU, torch elsewhere), ``"numba"`` or ``"torch"``.
    """

    #: Its name in run params and tables (``variant.dnut.<arg>``).
    short_name: ClassVar[str] = "dnut"

    def __init__(self, metric: str = "path", encoding: str = "raw", *, distance_scale: float = 2.0,
                 block_corner_cutting: bool | None = None, table_max_bytes: int = TABLE_MAX_BYTES,
                 in_keys: Sequence[str] | None = None, out_keys: Sequence[str] | None = None,
                 backend: str = "auto") -> None:
        given_in_keys = in_keys
        in_keys = list(in_keys) if in_keys is not None else [GRID_KEY, "position", "map_id"]
        out_keys = list(out_keys) if out_keys is not None else ["nearest_dirty"]
        if len(in_keys) != 3:
            raise ValueError(f"in_keys: expected 3 keys (grid, position, map_id), got {in_keys}")
        if len(out_keys) != 1:
            raise ValueError(f"out_keys: expected 1 key, got {out_keys}")
        if isinstance(distance_scale, bool) or not isinstance(distance_scale, (int, float)) \
                or not distance_scale > 0:
            raise ValueError(f"distance_scale: expected a number > 0, got {distance_scale!r}")
        super().__init__(in_keys=in_keys, out_keys=out_keys)
        self.follow_env_map(given_in_keys)
        self.metric = check_choice("metric", metric, METRICS)
        self.encoding = check_choice("encoding", encoding, ENCODINGS)
        if self.encoding == "step" and self.metric != "path":
            raise ValueError(f"encoding='step' follows paths around obstacles: expected metric='path', "
                             f"got metric={self.metric!r}")
        self.backend = check_choice("backend", backend, BACKENDS)
        self.distance_scale = float(distance_scale)
        self.table_max_bytes = int(table_max_bytes)
        self._block_given = block_corner_cutting
        self._tables: _PathTables | None = None
        self._offsets: np.ndarray | None = None

    @property
    def size(self) -> int:
        """Values per env: 2 (raw) or 3 (bounded, step)."""
        return 2 if self.encoding == "raw" else 3

    @property
    def policy_keys(self) -> list[str]:
        """The keys a policy reads, in order (what ``make_transforms`` concatenates)."""
        return list(self.out_keys)

    def _map_key_changed(self) -> None:
        self._tables = None

    def path_tables(self) -> _PathTables | None:
        """The parent env bank's path tables (built on first use), or None: use a BFS."""
        if self.in_keys[0] != GRID_KEY:  # the tables describe the full map only
            return None
        env = base_env_of(self)
        bank = getattr(env, "bank", None)
        if bank is None:
            return None
        block = block_corner_cutting_of(self, self._block_given, env)
        tables = self._tables
        if tables is not None and tables.bank is bank and tables.block == block:
            return tables
        m, h, w = bank.grid.shape
        if h * w > 32767 or 4 * m * (h * w) ** 2 > self.table_max_bytes:
            self._tables = None
            return None
        self._tables = _PathTables(bank, block)
        return self._tables

    def _euclidean_offsets(self, h: int, w: int) -> np.ndarray:
        if self._offsets is None or self._offsets.shape[0] != (2 * h - 1) * (2 * w - 1):
            self._offsets = euclidean_offsets(h, w)
        return self._offsets

    def _compute_numba(self, grid: torch.Tensor, pos: torch.Tensor, map_id: torch.Tensor) -> torch.Tensor:
        n, h, w = grid.shape
        out = torch.empty((n, self.size), dtype=torch.float32)
        mode, scale = _MODES[self.encoding], self.distance_scale
        if self.metric == "euclidean":
            observations_numba.nearest_by_offsets(grid.numpy(), pos.numpy(), self._euclidean_offsets(h, w),
                                        block_corner_cutting_of(self, self._block_given), mode, scale, out.numpy())
            return out
        tables = self.path_tables()
        if tables is not None:
            observations_numba.nearest_by_table(grid.reshape(n, h * w).numpy(), pos.numpy(), map_id.numpy(),
                                      tables.order.numpy(), tables.dist.numpy(), w, mode, scale, out.numpy())
        else:
            block = block_corner_cutting_of(self, self._block_given)
            observations_numba.nearest_by_bfs(grid.numpy(), pos.numpy(), block, mode, scale, out.numpy())
        if self.encoding == "step":
            observations_numba.step_toward(grid.numpy(), pos.numpy(), block_corner_cutting_of(self, self._block_given),
                                 scale, out.numpy())
        return out

    def _compute_torch(self, grid: torch.Tensor, pos: torch.Tensor, map_id: torch.Tensor) -> torch.Tensor:
        if self.metric == "euclidean":
            target, dist = observations_torch.nearest_by_euclid(grid, pos, block_corner_cutting_of(self, self._block_given))
        else:
            tables = self.path_tables()
            if tables is not None:
                target, dist = observations_torch.nearest_by_table(grid, pos, map_id, tables.dist_on(grid.device))
            else:
                block = block_corner_cutting_of(self, self._block_given)
                target, dist = observations_torch.nearest_by_bfs(grid, pos, block)
        out = observations_torch.encode(target, dist, pos, grid.shape[-1], _MODES[self.encoding], self.distance_scale)
        if self.encoding == "step":
            out = observations_torch.step_toward(grid, pos, out, block_corner_cutting_of(self, self._block_given),
                                         self.distance_scale)
        return out

    def _compute(self, grid: torch.Tensor, pos: torch.Tensor, map_id: torch.Tensor) -> torch.Tensor:
        lead = grid.shape[:-2]
        if grid.ndim != 3:
            grid = grid.reshape(-1, *grid.shape[-2:])
            pos, map_id = pos.reshape(-1, 2), map_id.reshape(-1)
        if use_numba(self.backend, grid.device):
            out = self._compute_numba(grid, pos, map_id)
        else:
            out = self._compute_torch(grid, pos, map_id)
        return out if len(lead) == 1 else out.reshape(*lead, self.size)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        grid_key, pos_key, map_key = self.in_keys
        out = self._compute(batch_rows(next_tensordict, grid_key), batch_rows(next_tensordict, pos_key),
                            batch_rows(next_tensordict, map_key))
        next_tensordict.set(self.out_keys[0], out)
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        shape, device = (*observation_spec.shape, self.size), observation_spec.device
        if self.encoding == "raw":
            spec = Unbounded(shape=shape, dtype=torch.float32, device=device)
        else:
            spec = Bounded(-1.0, 1.0, shape=shape, dtype=torch.float32, device=device)
        observation_spec[self.out_keys[0]] = spec
        return observation_spec
